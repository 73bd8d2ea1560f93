"""3D problem files end to end: read, solve, solution file, VTU, view.

Every check can fail: the cantilever against its closed form through
``femnet solve``, a planar network against the 2D solve, a rotated copy,
Maxwell-Betti reciprocity, Clapeyron, a periodic lattice under strain, the
spin removal and its refusals, malformed files.
"""

import json
from dataclasses import replace

import numpy as np
import pytest

from femnet.cli import main
from femnet.errors import FemnetError, FloppyNetworkError
from femnet.io.npz import load_solution
from femnet.io.problemfile import problem_from_dict, problem_to_dict
from femnet.problem import Problem, solve


def random_rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


# --------------------------------------------------------------------- cantilever

def cantilever_doc(t, n, ell, mu, kappa, kappa_t, F, M):
    pts = np.outer(np.linspace(0, ell, n + 1), t) + np.array([0.3, -0.2, 0.1])
    return {"femnet_problem": 1, "dim": 3, "nodes": pts.tolist(),
            "material": {"mu": mu, "kappa": kappa, "kappa_t": kappa_t},
            "fibres": [{"nodes": list(range(n + 1))}],
            "supports": [{"node": 0, "fix": ["x", "y", "z", "theta"]}],
            "loads": [{"node": n, "force": list(F)}, {"node": n, "fibre": 0, "moment": list(M)}]}


@pytest.mark.parametrize("n", [1, 4])
def test_cantilever_closed_form_through_femnet_solve(tmp_path, n):
    rng = np.random.default_rng(3)
    t = rng.normal(size=3)
    t /= np.linalg.norm(t)
    ell, mu, kappa, kappa_t = 1.7, 40.0, 0.8, 0.35
    F, M = rng.normal(size=3), rng.normal(size=3)
    doc = cantilever_doc(t, n, ell, mu, kappa, kappa_t, F, M)
    (tmp_path / "c.json").write_text(json.dumps(doc))
    out = tmp_path / "c.npz"
    assert main(["solve", str(tmp_path / "c.json"), "-o", str(out)]) == 0
    model, d = load_solution(out)
    assert model.dim == 3
    Fp, Mp = F - (F @ t) * t, M - (M @ t) * t
    u = (F @ t) * ell / mu * t + Fp * ell ** 3 / (3 * kappa) + np.cross(Mp, t) * ell ** 2 / (2 * kappa)
    th = (np.cross(t, Fp) * ell ** 2 / (2 * kappa) + Mp * ell / kappa
          + (M @ t) * ell / kappa_t * t)
    scale = np.abs(u).max()
    assert np.abs(d["displacement"][n] - u).max() < 1e-10 * scale
    assert np.abs(d["rotation"][-1, 1] - th).max() < 1e-10 * np.abs(th).max()
    assert d["displacement"].shape == (n + 1, 3) and d["rotation"].shape == (n, 2, 3)
    # member forces: tension F.t, torque M.t everywhere; energies of the closed form
    assert np.allclose(d["axial_force"], F @ t, rtol=0, atol=1e-10 * np.abs(F).max())
    assert np.allclose(d["torque"], M @ t, rtol=0, atol=1e-10 * np.abs(M).max())
    assert np.isclose(d["stretch_energy"].sum(), (F @ t) ** 2 * ell / (2 * mu), rtol=1e-10)
    assert np.isclose(d["twist_energy"].sum(), (M @ t) ** 2 * ell / (2 * kappa_t), rtol=1e-10)
    work = 0.5 * (F @ u + M @ th)                          # Clapeyron: E = 1/2 f . u
    total = sum(d[k].sum() for k in ("stretch_energy", "bend_energy", "twist_energy"))
    assert np.isclose(total, work, rtol=1e-10)
    # the nodes' forces on the segment ends, and the support's reaction
    assert np.allclose(d["end_force"][-1, 1], F, atol=1e-10) and np.allclose(d["end_moment"][-1, 1], M, atol=1e-10)
    tip = np.asarray(doc["nodes"][n]) - np.asarray(doc["nodes"][0])
    assert np.allclose(d["reaction"][0], -F, atol=1e-10)
    assert np.allclose(d["reaction_moment"][0], -(M + np.cross(tip, F)), atol=1e-10)
    assert np.allclose(d["end_force"][0, 0], -F, atol=1e-10)


def test_cantilever_vtu_and_view(tmp_path):
    pytest.importorskip("pyvista")
    import meshio
    doc = cantilever_doc(np.array([0.0, 0.6, 0.8]), 3, 1.0, 10.0, 1.0, 0.5, [0.1, 0.2, -0.1],
                         [0.0, 0.1, 0.3])
    (tmp_path / "c.json").write_text(json.dumps(doc))
    assert main(["solve", str(tmp_path / "c.json"), "-o", str(tmp_path / "c.npz"),
                 "--vtu", str(tmp_path / "c.vtu")]) == 0
    mesh = meshio.read(tmp_path / "c.vtu")
    assert np.allclose(mesh.points, doc["nodes"])
    _, d = load_solution(tmp_path / "c.npz")
    assert np.array_equal(mesh.point_data["displacement"], d["displacement"])
    assert np.array_equal(mesh.cell_data["end_moment_b"][0], d["end_moment"][:, 1])
    assert np.array_equal(mesh.cell_data["rotation_a"][0], d["rotation"][:, 0])
    for src, field in (("c.npz", "displacement"), ("c.vtu", "twist_energy")):
        shot = tmp_path / f"{src}.png"
        assert main(["view", str(tmp_path / src), "--field", field, "--screenshot", str(shot)]) == 0
        assert shot.stat().st_size > 1000


# ------------------------------------------------------------------ planar limit

def embed(prob):
    """The 2D ``prob`` at z = 0 in 3D, every node held in z."""
    n = prob.n_nodes
    fix = np.column_stack([prob.fix[:, :2], np.ones(n, bool), prob.fix[:, 2]])
    z = lambda a: np.column_stack([a, np.zeros(len(a))])
    return replace(prob, points=z(prob.points), fix=fix, prescribed=z(prob.prescribed),
                   force=z(prob.force),
                   moment_value=np.column_stack([np.zeros((len(prob.moment_value), 2)),
                                                 prob.moment_value]))


def planar_problems():
    from femnet.network import make_disc_network
    from femnet.problem.convert import network_to_problem
    net = make_disc_network(12.0, R=1.2, seed=4, lam=0.3)
    yield "network", network_to_problem(net, force=[0.3, -0.7])
    yield "spring dipole", network_to_problem(net, dipole=0.05, joint="spring", k_theta=0.01)
    welded = Problem.read("tests/data/reference/welded.json")
    yield "welded", welded
    cant = Problem.read("tests/data/reference/cantilever.json")
    yield "cantilever", cant


@pytest.mark.parametrize("name,prob", list(planar_problems()), ids=lambda v: v if isinstance(v, str) else "")
def test_planar_problem_in_3d_equals_the_2d_solve(name, prob):
    s2 = solve(prob)
    s3 = solve(embed(prob))
    tol = 1e-9
    u = np.abs(s2.displacement).max()
    assert np.abs(s3.displacement[:, :2] - s2.displacement).max() <= tol * u
    assert np.abs(s3.displacement[:, 2]).max() <= tol * u
    th = np.abs(s2.rotation).max()
    assert np.abs(s3.rotation[..., 2] - s2.rotation).max() <= tol * th
    assert np.abs(s3.rotation[..., :2]).max() <= tol * th
    N = np.abs(s2.axial_force).max()
    assert np.abs(s3.axial_force - s2.axial_force).max() <= tol * N
    e = s2.energy
    assert abs(s3.energy - e) <= tol * e
    assert np.abs(s3.bend_energy - s2.bend_energy).max() <= tol * e
    assert np.abs(s3.twist_energy).max() <= tol * e
    assert np.abs(s3.end_moment[..., 2] - s2.moment).max() <= tol * max(np.abs(s2.moment).max(), 1e-300)
    assert np.abs(s3.reaction[:, :2] - s2.reaction).max() <= tol * np.abs(s2.reaction).max()
    assert np.abs(s3.reaction_moment[:, 2] - s2.reaction_moment).max() <= \
        tol * max(np.abs(s2.reaction_moment).max(), N)


# ----------------------------------------------------------- rotated, reciprocal

def frame3d(kind="welded", seed=0):
    """A small 3D frame: bent fibres welded (or hinged) at their crosslinks,
    clamped at node 0 and held in x, y, z at nodes 5 and 9, plus two straight
    single-segment braces between ball joints (they spin)."""
    rng = np.random.default_rng(seed)
    pts = rng.random((12, 3))
    fibres = [[0, 1, 2, 3], [3, 4, 5], [5, 6, 7, 0], [2, 8, 9], [9, 10, 6], [8, 11, 4],
              [1, 10], [7, 11]]
    prob = Problem.from_fibres(pts, fibres, mu=rng.uniform(5, 20, len(fibres)),
                               kappa=rng.uniform(0.1, 1, len(fibres)), joint=kind,
                               kappa_t=rng.uniform(0.1, 1, len(fibres)))
    prob.joint[[1, 10, 7, 11]] = 0                  # the braces' ends: ball joints
    prob.fix[0] = True
    prob.fix[[5, 9], :3] = True
    prob.force = rng.normal(size=prob.force.shape)
    prob.moment_node = np.array([3, 8])
    prob.moment_fibre = np.array([0, 5])
    prob.moment_value = rng.normal(size=(2, 3))
    return prob


def rotated(prob, Q):
    return replace(prob, points=prob.points @ Q.T, force=prob.force @ Q.T,
                   prescribed=prob.prescribed @ Q.T, moment_value=prob.moment_value @ Q.T)


def test_rotated_copy_same_forces_and_energies_rotated_displacements():
    prob = frame3d()
    Q = random_rotation(7)
    a, b = solve(prob), solve(rotated(prob, Q))
    assert any("spin of 2 straight fibres" in s for s in a.notes)
    tol = 1e-9
    for k in ("axial_force", "torque", "stretch_energy", "bend_energy", "twist_energy"):
        x, y = getattr(a, k), getattr(b, k)
        assert np.abs(x - y).max() <= tol * np.abs(x).max(), k
    u = np.abs(a.displacement).max()
    assert np.abs(b.displacement - a.displacement @ Q.T).max() <= tol * u
    for k in ("end_force", "end_moment"):
        x = getattr(a, k)
        assert np.abs(getattr(b, k) - x @ Q.T).max() <= tol * np.abs(x).max(), k
    # rotations agree up to the braces' free spins (fixed by a frame-dependent component)
    braces = np.isin(prob.filament, a.model.spins)
    r = a.rotation[~braces]
    assert np.abs(b.rotation[~braces] - r @ Q.T).max() <= tol * np.abs(r).max()
    assert np.abs(b.reaction - a.reaction @ Q.T).max() <= tol * np.abs(a.reaction).max()


def test_reciprocity_between_two_sources():
    base = frame3d(seed=2).with_loads(force=np.zeros((12, 3)))
    base.moment_node = base.moment_node[:0]
    base.moment_fibre = base.moment_fibre[:0]
    base.moment_value = base.moment_value[:0]
    rng = np.random.default_rng(5)
    f1, f2 = rng.normal(size=3), rng.normal(size=3)
    p1, p2 = base.with_loads(force=np.zeros((12, 3))), base.with_loads(force=np.zeros((12, 3)))
    p1.force[4], p2.force[10] = f1, f2
    u1, u2 = solve(p1).displacement, solve(p2).displacement
    assert abs(f1 @ u2[4] - f2 @ u1[10]) <= 1e-10 * abs(f1 @ u1[4])
    # a moment as the second source: f1 . u3 = m3 . theta1 (fibre 4 at node 9: its first end)
    m3 = rng.normal(size=3)
    p3 = replace(base, moment_node=np.array([9]), moment_fibre=np.array([4]),
                 moment_value=m3[None])
    s1 = solve(p1)
    seg = int(np.nonzero((base.segments[:, 0] == 9) & (base.filament == 4))[0][0])
    assert abs(f1 @ solve(p3).displacement[4] - m3 @ s1.rotation[seg, 0]) <= \
        1e-10 * abs(f1 @ u1[4])


# ------------------------------------------------------------ periodic and units

def cubic_lattice(k=2, W=(1.0, 1.3, 0.8)):
    """A periodic k^3 lattice of welded straight fibres along x, y and z
    (each fibre a closed loop through the box)."""
    W = np.asarray(W)
    idx = np.arange(k ** 3).reshape(k, k, k)
    g = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3)
    pts = (g + 0.5) * W / k
    fibres, shifts = [], []
    for ax in range(3):
        for a in range(k):
            for b in range(k):
                sl = [a, b]
                sl.insert(ax, slice(None))
                chain = idx[tuple(sl)].tolist()
                fibres.append(chain + [chain[0]])
                sh = np.zeros((k, 3), np.int64)
                sh[-1, ax] = 1
                shifts.append(sh)
    return Problem.from_fibres(pts, fibres, mu=3.0, kappa=0.2, box=W, shifts=shifts,
                               joint="welded")


def test_periodic_lattice_under_strain_is_affine(tmp_path):
    prob = cubic_lattice()
    E = np.diag([0.01, -0.02, 0.015])
    prob.strain = E
    s = solve(prob)
    W = prob.box
    # every fibre along axis i stretches by E_ii: energy 1/2 mu E_ii^2 W_i per fibre, 4 per axis
    expect = sum(4 * 0.5 * 3.0 * E[i, i] ** 2 * W[i] for i in range(3))
    assert np.isclose(s.energy, expect, rtol=1e-10)
    u = s.displacement
    affine = prob.points @ E.T
    assert np.abs((u - u.mean(0)) - (affine - affine.mean(0))).max() < 1e-10
    assert any("mean node displacement" in n for n in s.notes)
    import meshio
    from femnet.io.vtu import write_vtu
    write_vtu(tmp_path / "l.vtu", prob, s)
    mesh = meshio.read(tmp_path / "l.vtu")
    cross = prob.shift.any(axis=1)
    assert mesh.points.shape == (prob.n_nodes + cross.sum(), 3)
    ends = mesh.cells[0].data
    assert np.allclose(mesh.points[ends[:, 1]] - mesh.points[ends[:, 0]], prob.segment_vectors())
    image_u = mesh.point_data["displacement"][prob.n_nodes:]
    assert np.allclose(image_u, u[prob.segments[cross, 1]] + (prob.shift[cross] * W) @ E.T)


def test_units_scaling_in_3d():
    prob = frame3d()
    big = replace(prob, points=prob.points * 2.0 ** 80, fibre_mu=prob.fibre_mu * 2.0 ** -70,
                  fibre_kappa=prob.fibre_kappa * 2.0 ** 90, fibre_kappa_t=prob.fibre_kappa_t * 2.0 ** 90,
                  force=prob.force * 2.0 ** -70, moment_value=prob.moment_value * 2.0 ** 10)
    a, b = solve(prob), solve(big)
    assert np.allclose(b.displacement, a.displacement * 2.0 ** 80, rtol=1e-9, atol=1e-9 * 2.0 ** 80)
    assert np.allclose(b.torque, a.torque * 2.0 ** 10, rtol=1e-9, atol=1e-9 * 2.0 ** 10)
    assert np.isclose(b.energy, a.energy * 2.0 ** 10, rtol=1e-9)


# ------------------------------------------------------------------ spins, supports

def test_spin_of_straight_fibres_reported_and_torque_refused():
    prob = frame3d("welded")
    s = solve(prob)
    assert list(s.model.spins) == [6, 7]
    axis = prob.points[10] - prob.points[1]
    axis /= np.linalg.norm(axis)
    # a moment across the brace's axis is carried; one along it has no equilibrium
    side = np.cross(axis, [0.3, 0.1, 0.5])
    ok = replace(prob, moment_node=np.array([1]), moment_fibre=np.array([6]),
                 moment_value=side[None])
    r = solve(ok)
    assert np.isclose(r.energy, 0.5 * (ok.force * r.displacement).sum()
                      + 0.5 * side @ r.rotation[prob.fibre_start[6], 0], rtol=1e-9)
    bad = replace(ok, moment_value=(side + 0.1 * axis)[None])
    with pytest.raises(FemnetError, match="torque .* about its own axis") as exc:
        solve(bad)
    assert "\n" not in str(exc.value)


def test_piece_held_on_one_line_rotates_about_it():
    prob = frame3d("welded")
    prob.fix[:] = False
    prob.fix[[0, 1], :3] = True                     # two held nodes: a line through both
    with pytest.raises(FloppyNetworkError, match="rotate freely about the line"):
        solve(prob)
    prob.fix[0, 3] = True                           # clamped: fine
    solve(prob)


def test_straight_chain_held_at_its_ends_only_spins():
    pts = np.outer(np.linspace(0, 1, 4), [1.0, 2.0, 2.0])
    prob = Problem.from_fibres(pts, [[0, 1, 2, 3]], kappa=0.5)
    prob.fix[[0, 3], :3] = True
    prob.force[1] = [0.0, 1.0, -1.0]
    s = solve(prob)
    assert any("spin of 1 straight fibre " in n for n in s.notes)
    assert s.displacement[1] @ prob.force[1] > 0


# ----------------------------------------------------------------- files

def test_problem_file_roundtrip_3d(tmp_path):
    prob = frame3d("spring")
    prob.k_theta[:] = 0.7
    prob.fix[2, 3] = True
    prob.prescribed[5] = [0.01, 0.0, -0.02]
    prob.fibre_kappa_t[3] = 9.0
    back = problem_from_dict(json.loads(json.dumps(problem_to_dict(prob))))
    for k in ("points", "segments", "filament", "fibre_mu", "fibre_kappa", "fibre_kappa_t",
              "joint", "k_theta", "fix", "prescribed", "force", "moment_node", "moment_fibre",
              "moment_value"):
        assert np.array_equal(getattr(back, k), getattr(prob, k)), k
    s = solve(prob)
    assert s.spring_energy.shape[0] > 0 and s.twist_energy.shape == (prob.n_segments,)
    path = tmp_path / "s.npz"
    from femnet.io.npz import save_solution
    save_solution(path, s)
    model, d = load_solution(path)
    assert np.array_equal(model.fibre_kappa_t, prob.fibre_kappa_t)
    for k in ("displacement", "rotation", "torque", "end_force", "end_moment", "twist_energy",
              "reaction", "reaction_moment", "spring_energy"):
        assert np.array_equal(d[k], getattr(s, k)), k


def test_torsion_moduli_beyond_double_precision_refused():
    prob = frame3d()
    prob.fibre_kappa_t[2] = 1e-320
    with pytest.raises(FemnetError, match=r"fibres\[2\].kappa_t: .* beyond the range of double"):
        solve(prob)


def test_kappa_t_defaults_to_the_solid_rod_ratio():
    from femnet.frame.elements import KAPPA_T_RATIO
    doc = cantilever_doc(np.array([1.0, 0, 0]), 1, 1.0, 1.0, 0.9, 0.1, [0, 0, 0], [1.0, 0, 0])
    del doc["material"]["kappa_t"]
    prob = problem_from_dict(doc)
    assert prob.fibre_kappa_t is None and np.allclose(prob.kappa_t, KAPPA_T_RATIO * 0.9)
    s = solve(prob)
    assert np.isclose(s.rotation[0, 1, 0], 1.0 / (KAPPA_T_RATIO * 0.9), rtol=1e-12)


def good_doc():
    return cantilever_doc(np.array([0.0, 0.6, 0.8]), 2, 1.0, 10.0, 1.0, 0.5, [0.1, 0.2, -0.1],
                          [0.0, 0.1, 0.3])


def _set(path, value):
    def edit(doc):
        *head, last = path
        d = doc
        for k in head:
            d = d[k]
        d[last] = value
        return doc
    return edit


BAD = [
    (_set(["dim"], 4), "dim: expected 2 or 3"),
    (_set(["dim"], True), "dim: expected 2 or 3"),
    (_set(["nodes", 1], [0.0, 1.0]), r"nodes\[1\]: expected a triple"),
    (_set(["loads", 0, "force"], [1.0, 2.0]), r"loads\[0\].force: expected a triple"),
    (_set(["loads", 1, "moment"], 0.5), r"loads\[1\].moment: expected a triple"),
    (_set(["supports", 0, "fix"], ["x", "w"]), r"supports\[0\].fix\[1\]: unknown dof \"w\" \(x, y, z or theta\)"),
    (_set(["supports", 0, "displacement"], [0.0, 0.0]), r"supports\[0\].displacement: expected a triple"),
    (_set(["material", "kappa_t"], -1.0), "material.kappa_t: must be positive"),
    (_set(["fibres", 0, "kappa_t"], "stiff"), r"fibres\[0\].kappa_t: expected a finite number"),
    (_set(["box"], [1.0, 2.0]), "box: expected a triple"),
    (_set(["box"], [1.0, 2.0, 0.0]), "box: sides must be positive"),
]


@pytest.mark.parametrize("edit,msg", BAD)
def test_bad_3d_files_are_one_line_errors(edit, msg):
    with pytest.raises(FemnetError, match=msg) as exc:
        problem_from_dict(edit(good_doc()), "p.json")
    assert "\n" not in str(exc.value) and str(exc.value).startswith("p.json: ")


def test_bad_3d_periodic_entries():
    doc = good_doc()
    doc["box"] = [5.0, 5.0, 5.0]
    doc["fibres"][0]["shifts"] = [[0, 0], [0, 0]]
    with pytest.raises(FemnetError, match=r"fibres\[0\].shifts\[0\]: expected a triple"):
        problem_from_dict(doc, "p.json")
    doc["fibres"][0]["shifts"] = [[0, 0, 0], [0, 0, 0]]
    doc["strain"] = [[0.0, 0.0], [0.0, 0.0]]
    with pytest.raises(FemnetError, match=r"strain: expected \[\[exx, exy, exz\]"):
        problem_from_dict(doc, "p.json")


def test_3d_keys_refused_in_2d():
    doc = {"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "material": {"kappa": 1.0, "kappa_t": 1.0},
           "fibres": [{"nodes": [0, 1]}]}
    with pytest.raises(FemnetError, match="material: unknown key 'kappa_t'"):
        problem_from_dict(doc, "p.json")
    doc["material"] = {"kappa": 1.0}
    doc["supports"] = [{"node": 0, "fix": ["x", "y", "z"]}]
    with pytest.raises(FemnetError, match=r"unknown dof \"z\" \(x, y or theta\)"):
        problem_from_dict(doc, "p.json")


# ------------------------------------------------------------ 3D fibre tables

def brute_closest(p0, p1, q0, q1):
    """Closest points of two segments by enumeration: the four end-to-segment
    projections and the interior critical point of the two lines."""
    def onto(x, a, b):
        s = np.clip((x - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        return a + s * (b - a)
    cands = [(p0, onto(p0, q0, q1)), (p1, onto(p1, q0, q1)),
             (onto(q0, p0, p1), q0), (onto(q1, p0, p1), q1)]
    u, v, w = p1 - p0, q1 - q0, q0 - p0
    A = np.array([[u @ u, -(u @ v)], [-(u @ v), v @ v]])
    if abs(np.linalg.det(A)) > 1e-14:
        s, r = np.linalg.solve(A, [u @ w, -(v @ w)])
        if 0 <= s <= 1 and 0 <= r <= 1:
            cands.append((p0 + s * u, q0 + r * v))
    return min(cands, key=lambda c: np.linalg.norm(c[0] - c[1]))


def random_rods(n, length, seed):
    rng = np.random.default_rng(seed)
    c = rng.random((n, 3))
    t = rng.normal(size=(n, 3))
    t /= np.linalg.norm(t, axis=1)[:, None]
    return [np.array([ci - 0.5 * length * ti, ci + 0.5 * length * ti]) for ci, ti in zip(c, t)]


def crosslinks_by_fibres(prob):
    """{sorted fibres at a node: its position} over the nodes of two or more fibres."""
    from femnet.problem.model import node_fibre_pairs
    on = {}
    for node, fib in node_fibre_pairs(prob.segments.ravel(), np.repeat(prob.filament, 2)):
        on.setdefault(int(node), []).append(int(fib))
    return {tuple(sorted(fs)): prob.points[node] for node, fs in on.items() if len(fs) > 1}


def test_capture_crosslinks_against_brute_force():
    from femnet.problem.fibres3d import problem_from_fibres3d
    rods, D = random_rods(40, 0.5, 11), 0.06
    expect = {}
    for i in range(len(rods)):
        for j in range(i + 1, len(rods)):
            a, b = brute_closest(*rods[i], *rods[j])
            dist = np.linalg.norm(a - b)
            assert abs(dist - D) > 1e-6                     # no pair on the edge
            if dist <= D:
                expect[(i, j)] = 0.5 * (a + b)
    assert len(expect) > 10
    prob = problem_from_fibres3d(rods, D, keep_ends=True)
    assert prob.dim == 3 and prob.metadata["n_capture_pairs"] == len(expect)
    got = crosslinks_by_fibres(prob)
    assert set(got) == set(expect)
    for k, x in expect.items():
        assert np.abs(got[k] - x).max() < 1e-12
    # each fibre is the chain of its ends and crosslinks in order along it
    for f in range(prob.n_fibres):
        chain = prob.points[prob.fibre_nodes(f)]
        s = (chain - rods[f][0]) @ (rods[f][1] - rods[f][0])
        assert np.all(np.diff(s) > 0)


def test_capture_places_the_node_midway_between_skew_fibres():
    from femnet.problem.fibres3d import problem_from_fibres3d
    d = 0.01
    rods = [np.array([[-1.0, 0, 0], [1.0, 0, 0]]), np.array([[0.2, -1, d], [0.2, 1, d]])]
    prob = problem_from_fibres3d(rods, 2 * d, keep_ends=True)
    assert prob.n_nodes == 5
    assert any(np.allclose(p, [0.2, 0, d / 2]) for p in prob.points)
    far = problem_from_fibres3d(rods, 0.5 * d, keep_ends=True)
    assert far.n_nodes == 4


def test_femnet_problem_reads_3d_tables(tmp_path):
    rods = random_rods(300, 0.6, 1)
    table = tmp_path / "rods.csv"
    np.savetxt(table, np.array([r.ravel() for r in rods]), delimiter=",",
               header="x0,y0,z0,x1,y1,z1", comments="")
    from femnet.cli import main as cli
    out = tmp_path / "p.json"
    assert cli(["problem", "--fibres", str(table), "--capture", "0.03", "--crosslinks", "welded",
                "--kappa", "1e-3", "--kappa-t", "5e-4", "-o", str(out)]) == 0
    prob = Problem.read(out)
    assert prob.dim == 3 and np.all(prob.fibre_kappa_t == 5e-4)
    assert prob.metadata["capture"] == 0.03
    # polyline form of the same fibres: the same problem
    poly = tmp_path / "poly.csv"
    rows = [[k, *v] for k, r in enumerate(rods) for v in r]
    np.savetxt(poly, np.array(rows), delimiter=",", header="fibre,x,y,z", comments="")
    assert cli(["problem", "--fibres", str(poly), "--capture", "0.03", "--crosslinks", "welded",
                "--kappa", "1e-3", "--kappa-t", "5e-4", "-o", str(tmp_path / "q.json")]) == 0
    q = Problem.read(tmp_path / "q.json")
    assert np.array_equal(q.points, prob.points) and np.array_equal(q.segments, prob.segments)
    # held at the faces, pushed at the centre: solved through femnet solve
    wall = np.abs(prob.points - 0.5).max(axis=1) > 0.35
    prob.fix[wall, :3] = True
    prob.force[np.argmin(np.linalg.norm(prob.points - 0.5, axis=1))] = [0.0, 0.0, 1e-3]
    prob.write(tmp_path / "r.json")
    assert cli(["solve", str(tmp_path / "r.json"), "-o", str(tmp_path / "r.npz")]) == 0
    _, d = load_solution(tmp_path / "r.npz")
    energy = sum(d[k].sum() for k in ("stretch_energy", "bend_energy", "twist_energy"))
    assert np.isclose(energy, 0.5 * (prob.force * d["displacement"]).sum(), rtol=1e-9)


def test_3d_table_errors_are_one_line(tmp_path, capsys):
    from femnet.cli import main as cli
    table = tmp_path / "rods.csv"
    np.savetxt(table, np.array([r.ravel() for r in random_rods(5, 0.6, 1)]), delimiter=",")
    assert cli(["problem", "--fibres", str(table), "-o", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert "needs --capture D" in err and "\n" not in err
    assert cli(["problem", "--fibres", str(table), "--capture", "0.1", "--box", "1", "1",
                "-o", str(tmp_path / "p.json")]) == 2
    assert "--box: expected three sides WX WY WZ" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2,3,4,5\n")
    assert cli(["problem", "--fibres", str(bad), "--capture", "0.1", "-o", str(tmp_path / "p.json")]) == 2
    assert "expected 6 columns (x0,y0,z0,x1,y1,z1) or 4 (fibre,x,y,z), got 5" in capsys.readouterr().err


def periodic_brute_force(rods, D, W):
    """{(i, j): crosslink node wrapped into the box} over the 27 images of rod j."""
    shifts = W * np.array(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij")).reshape(3, -1).T
    out = {}
    for i in range(len(rods)):
        for j in range(i + 1, len(rods)):
            best = min((brute_closest(*rods[i], *(rods[j] + sh)) for sh in shifts),
                       key=lambda c: np.linalg.norm(c[0] - c[1]))
            dist = np.linalg.norm(best[0] - best[1])
            assert abs(dist - D) > 1e-6                     # no pair on the edge
            if dist <= D:
                out[(i, j)] = (0.5 * (best[0] + best[1])) % W
    return out


def test_periodic_3d_table_against_brute_force_over_images():
    from femnet.problem.fibres3d import problem_from_fibres3d
    W, D = 1.2, 0.06
    rods = [r * W for r in random_rods(60, 0.4, 7)]       # many leave the box
    expect = periodic_brute_force(rods, D, W)
    assert len(expect) > 20
    prob = problem_from_fibres3d(rods, D, keep_ends=True, box=[W, W, W])
    assert prob.metadata["n_capture_pairs"] == len(expect)
    assert np.all((prob.points >= 0) & (prob.points < W))
    got = crosslinks_by_fibres(prob)
    assert set(got) == set(expect)
    for k, x in expect.items():
        d = got[k] - x
        assert np.abs(d - W * np.round(d / W)).max() < 1e-12
    # every segment, unwrapped through its shift, is the traced piece of its fibre (kinked
    # by at most D/2 at each end): its length is the arc between its ends up to D
    a, b = prob.segments.T
    v = prob.points[b] + prob.shift * W - prob.points[a]
    arc = np.zeros(prob.n_segments)
    for f in range(prob.n_fibres):
        t = (rods[f][1] - rods[f][0]) / np.linalg.norm(rods[f][1] - rods[f][0])
        sel = prob.filament == f
        arc[sel] = v[sel] @ t
    assert np.all(arc > 0) and np.all(np.abs(np.linalg.norm(v, axis=1) - arc) <= D)


def test_periodic_3d_table_does_not_depend_on_the_origin():
    from femnet.problem.fibres3d import problem_from_fibres3d
    W, D = 1.2, 0.05
    rods = [r * W for r in random_rods(260, 0.4, 2)]
    p = problem_from_fibres3d(rods, D, box=[W, W, W], kappa=1e-3, joint="welded")
    shift = np.array([0.37, 1.01, 0.66])
    q = problem_from_fibres3d([r + shift for r in rods], D, box=[W, W, W], kappa=1e-3, joint="welded")
    assert (p.n_nodes, p.n_segments) == (q.n_nodes, q.n_segments) and p.n_segments > 200
    key = lambda pts: np.lexsort(np.round(pts, 9).T[::-1])        # the same nodes, row by row
    moved = (p.points + shift) % W
    assert np.allclose(moved[key(moved)], q.points[key(q.points)], atol=1e-12)
    strain = np.array([[0.0, 0.01, 0.0], [0.01, 0.0, 0.002], [0.0, 0.002, -0.003]])
    s1, s2 = (solve(replace(x, strain=strain)) for x in (p, q))
    assert np.isclose(s2.energy, s1.energy, rtol=1e-9) and s1.energy > 0
    np.testing.assert_allclose(np.sort(s2.axial_force), np.sort(s1.axial_force), atol=1e-11)
    with pytest.raises(FemnetError, match="three sides"):
        problem_from_fibres3d(rods, D, box=[W, W])
    with pytest.raises(FemnetError, match="half the box less the capture distance"):
        problem_from_fibres3d(rods, D, box=[1.0, 1.0, 1.0])


def test_femnet_problem_reads_periodic_3d_tables(tmp_path):
    W = 1.2
    rods = [r * W for r in random_rods(260, 0.4, 2)]
    table = tmp_path / "rods.csv"
    np.savetxt(table, np.array([r.ravel() for r in rods]), delimiter=",",
               header="x0,y0,z0,x1,y1,z1", comments="")
    out = tmp_path / "p.json"
    assert main(["problem", "--fibres", str(table), "--capture", "0.05", "--box", str(W), str(W), str(W),
                 "--crosslinks", "welded", "--kappa", "1e-3", "-o", str(out)]) == 0
    prob = Problem.read(out)
    assert prob.dim == 3 and np.allclose(prob.box, W) and prob.shift.shape == (prob.n_segments, 3)
    assert np.any(prob.shift != 0)
    prob.strain = np.array([[0.0, 0.01, 0.0], [0.01, 0.0, 0.0], [0.0, 0.0, 0.0]])
    prob.write(tmp_path / "s.json")
    assert main(["solve", str(tmp_path / "s.json"), "-o", str(tmp_path / "s.npz")]) == 0
    _, d = load_solution(tmp_path / "s.npz")
    energy = sum(d[k].sum() for k in ("stretch_energy", "bend_energy", "twist_energy"))
    assert energy > 0 and np.isclose(energy, solve(prob).energy, rtol=1e-10)


def test_contraction_and_nonlinear_in_3d(tmp_path):
    prob = frame3d()
    prob.points[1] = prob.points[2] + 1e-6          # an ultra-short segment on fibre 0
    s = solve(prob, min_length=1e-4)
    short = np.nonzero(prob.segment_lengths() < 1e-4)[0]
    assert len(short) == 1 and np.isnan(s.torque[short]).all() and np.isnan(s.end_force[short]).all()
    assert np.array_equal(s.displacement[1], s.displacement[2])
    assert any("contracted" in n for n in s.notes)
    prob.write(tmp_path / "p.json")
    from femnet.cli import main as cli
    assert cli(["solve", str(tmp_path / "p.json"), "--nonlinear", "-o", str(tmp_path / "s.npz")]) == 2


def test_real_mechanism_named_after_spins_are_removed(tmp_path):
    # two straight bars meeting at a ball joint in the plane z = 0, their far ends held
    # (with a third held node off their line): the joint moves freely in z; the spins
    # of the three straight bars alone are removed
    pts = [[0.0, 0, 0], [1.0, 0, 0], [0.5, 0.3, 0], [0.0, 1.0, 0.5]]
    prob = Problem.from_fibres(np.array(pts), [[0, 2], [1, 2], [0, 3]])
    prob.fix[[0, 1, 3], :3] = True
    prob.force[2] = [0.0, 1.0, 0.0]
    with pytest.raises(FloppyNetworkError, match=r"mechanism moves fibres \[0, 1\] \(nodes \[2\]\)"):
        solve(prob)
    prob.fix[2, 2] = True                           # held in z: the in-plane truss carries it
    s = solve(prob)
    assert np.abs(s.displacement[:, 2]).max() == 0 and s.bend_energy.max() < 1e-12 * s.energy
    assert any("spin of 3 straight fibres" in n for n in s.notes)
    problem_file = tmp_path / "truss.json"
    prob.write(problem_file)
    assert main(["solve", str(problem_file), "-o", str(tmp_path / "t.npz"),
                 "--vtu", str(tmp_path / "t.vtu")]) == 0


def test_3d_network_as_a_problem_file(tmp_path):
    """A generated 3D lattice (the 3D generators: skipped where they are absent)
    written as a problem file and strained: the x fibres stretch affinely."""
    pytest.importorskip("femnet.network.lattice3d")
    net, prob, sol = (tmp_path / n for n in ("n.npz", "p.json", "s.npz"))
    assert main(["network", "--dim", "3", "--lattice", "sc", "--cells", "3", "-o", str(net)]) == 0
    assert main(["problem", "--network", str(net), "--crosslinks", "welded", "-o", str(prob)]) == 0
    doc = json.loads(prob.read_text())
    assert doc["dim"] == 3
    doc["strain"] = [[0.01, 0, 0], [0, 0, 0], [0, 0, 0]]
    prob.write_text(json.dumps(doc))
    assert main(["solve", str(prob), "-o", str(sol)]) == 0
    model, d = load_solution(sol)
    W = model.box[0]
    n_x = 9                                         # x lines of a 3^3 simple-cubic lattice
    expect = n_x * 0.5 * model.fibre_mu[0] * 0.01 ** 2 * W
    assert np.isclose(sum(d[k].sum() for k in ("stretch_energy", "bend_energy", "twist_energy")),
                      expect, rtol=1e-10)
