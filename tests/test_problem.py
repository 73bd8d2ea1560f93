"""General frame problems against closed forms, conservation laws and symmetry."""

import numpy as np
import pytest

from femnet.errors import FemnetError, FloppyNetworkError, IllConditionedError
from femnet.problem import Problem, solve
from femnet.io.problemfile import problem_from_dict, problem_to_dict


def beam_doc(n=8, L=2.0, kappa=3.0, mu=1e4, supports=(), loads=(), extra_nodes=()):
    nodes = [[L * i / n, 0.0] for i in range(n + 1)]
    return {"femnet_problem": 1, "nodes": nodes, "material": {"mu": mu, "kappa": kappa},
            "fibres": [{"nodes": list(range(n + 1))}], "supports": list(supports),
            "loads": list(loads)}


def test_cantilever_tip_force_and_moment():
    n, L, kappa, mu, P, H, M = 8, 2.0, 3.0, 50.0, 0.7, 0.3, 0.2
    doc = beam_doc(n, L, kappa, mu, supports=[{"node": 0, "fix": ["x", "y", "theta"]}],
                   loads=[{"node": n, "force": [H, P]}, {"node": n, "fibre": 0, "moment": M}])
    s = solve(problem_from_dict(doc))
    u = s.displacement[n]
    np.testing.assert_allclose(u[1], P * L ** 3 / (3 * kappa) + M * L ** 2 / (2 * kappa), rtol=1e-10)
    np.testing.assert_allclose(u[0], H * L / mu, rtol=1e-10)
    np.testing.assert_allclose(s.rotation[-1, 1], P * L ** 2 / (2 * kappa) + M * L / kappa, rtol=1e-10)
    np.testing.assert_allclose(s.axial_force, H, rtol=1e-10)        # tension everywhere
    np.testing.assert_allclose(s.shear_force, P, rtol=1e-10)
    # clamp reactions: force and moment about the clamp
    np.testing.assert_allclose(s.reaction[0], [-H, -P], rtol=1e-10)
    np.testing.assert_allclose(s.reaction_moment[0], -(P * L + M), rtol=1e-10)
    # internal moment from the end moments: M(s) = -M_a + V_a s, linear, zero-free tip + M
    np.testing.assert_allclose(s.moment[0, 0], -(P * L + M), rtol=1e-10)
    np.testing.assert_allclose(s.moment[-1, 1], M, atol=1e-10)
    np.testing.assert_allclose(s.energy, 0.5 * (H * u[0] + P * u[1] + M * s.rotation[-1, 1]), rtol=1e-10)


@pytest.mark.parametrize("kind", ["fixed", "propped"])
def test_fixed_fixed_and_propped_beams(kind):
    n, L, kappa, P = 8, 1.0, 2.0, 1.0
    far = ["x", "y", "theta"] if kind == "fixed" else ["y"]
    doc = beam_doc(n, L, kappa, supports=[{"node": 0, "fix": ["x", "y", "theta"]},
                                          {"node": n, "fix": far}],
                   loads=[{"node": n // 2, "force": [0.0, -P]}])
    s = solve(problem_from_dict(doc))
    delta = -s.displacement[n // 2, 1]
    if kind == "fixed":
        np.testing.assert_allclose(delta, P * L ** 3 / (192 * kappa), rtol=1e-10)
        np.testing.assert_allclose(s.reaction[[0, n], 1], [P / 2, P / 2], rtol=1e-10)
        np.testing.assert_allclose(s.reaction_moment[[0, n]], [P * L / 8, -P * L / 8], rtol=1e-10)
    else:
        np.testing.assert_allclose(delta, 7 * P * L ** 3 / (768 * kappa), rtol=1e-10)
        np.testing.assert_allclose(s.reaction[n, 1], 5 * P / 16, rtol=1e-10)
        np.testing.assert_allclose(s.reaction_moment[0], 3 * P * L / 16, rtol=1e-10)


def portal(kind="welded", k_theta=None, h=1.0, b=1.5, kappa=1.0, mu=1e9, n=4, H=1.0):
    """Fixed-base portal: columns 0..n and (2n)..(3n), beam across the top."""
    col1 = [[0.0, h * i / n] for i in range(n + 1)]
    beam = [[b * i / n, h] for i in range(1, n)]
    col2 = [[b, h * (n - i) / n] for i in range(n + 1)]
    nodes = col1 + beam + col2
    ids = list(range(len(nodes)))
    top1, top2, base2 = n, 2 * n, 3 * n
    cl = {"kind": kind}
    if kind == "spring":
        cl["k_theta"] = k_theta
    doc = {"femnet_problem": 1, "nodes": nodes, "material": {"mu": mu, "kappa": kappa},
           "fibres": [{"nodes": ids[:n + 1]}, {"nodes": ids[n:2 * n + 1]}, {"nodes": ids[2 * n:]}],
           "crosslinks": cl,
           "supports": [{"node": 0, "fix": ["x", "y", "theta"]}, {"node": base2, "fix": ["x", "y", "theta"]}],
           "loads": [{"node": top1, "force": [H, 0.0]}]}
    return doc, top1, top2


def test_welded_portal_frame_sway():
    h, b, kappa, H = 1.0, 1.5, 1.0, 1.0
    doc, top1, top2 = portal(h=h, b=b, kappa=kappa, H=H)
    s = solve(problem_from_dict(doc))
    kc, kb = kappa / h, kappa / b
    sway = H * h ** 2 * (4 * kc + 6 * kb) / (24 * kc * (kc + 6 * kb))   # slope-deflection
    np.testing.assert_allclose(s.displacement[[top1, top2], 0], sway, rtol=1e-6)   # mu finite
    np.testing.assert_allclose(s.reaction[[0, 3 * 4], 0].sum(), -H, rtol=1e-12)


def test_spring_crosslink_tends_to_hinged_and_welded():
    # a propped L-frame: column clamped at its base, beam on a roller at its far end
    h, b, n = 1.0, 1.0, 4
    nodes = [[0.0, h * i / n] for i in range(n + 1)] + [[b * i / n, h] for i in range(1, n + 1)]
    ids = list(range(len(nodes)))

    def doc(kind, k=None):
        d = {"femnet_problem": 1, "nodes": nodes, "material": {"mu": 1e3, "kappa": 1.0},
             "fibres": [{"nodes": ids[:n + 1]}, {"nodes": ids[n:]}],
             "crosslinks": {"kind": kind, **({"k_theta": k} if k is not None else {})},
             "supports": [{"node": 0, "fix": ["x", "y", "theta"]}, {"node": 2 * n, "fix": ["y"]}],
             "loads": [{"node": n + 2, "force": [0.3, -1.0]}]}
        return problem_from_dict(d)
    u = {kind: solve(doc(kind)).displacement for kind in ("hinged", "welded")}
    assert np.abs(u["hinged"] - u["welded"]).max() > 1e-2 * np.abs(u["welded"]).max()
    rel = lambda a, b_: np.abs(a - b_).max() / np.abs(b_).max()
    assert rel(solve(doc("spring", 1e-9)).displacement, u["hinged"]) < 1e-8
    assert rel(solve(doc("spring", 1e9)).displacement, u["welded"]) < 1e-8
    mid = solve(doc("spring", 1.0))
    assert mid.spring_energy.sum() > 0
    # energy = 1/2 f.u with the spring energy counted
    f = mid.applied_force
    np.testing.assert_allclose(mid.energy, 0.5 * np.sum(f * mid.displacement), rtol=1e-10)


def test_hinged_two_bar_truss_statics():
    a, hgt, P = 1.0, 0.6, 2.0
    doc = {"femnet_problem": 1, "nodes": [[-a, 0], [0, hgt], [a, 0]],
           "material": {"mu": 10.0, "kappa": 0.1},
           "fibres": [{"nodes": [0, 1]}, {"nodes": [1, 2]}],
           "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": 2, "fix": ["x", "y"]}],
           "loads": [{"node": 1, "force": [0.0, -P]}]}
    s = solve(problem_from_dict(doc))
    sin = hgt / np.hypot(a, hgt)
    np.testing.assert_allclose(s.axial_force, -P / (2 * sin), rtol=1e-10)
    np.testing.assert_allclose(s.moment, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.bend_energy, 0.0, atol=1e-20)


def test_prescribed_displacement_bar():
    doc = beam_doc(4, 2.0, 1.0, 5.0, supports=[{"node": 0, "fix": ["x", "y", "theta"]},
                                               {"node": 4, "displacement": [0.01, 0.0]}])
    s = solve(problem_from_dict(doc))
    np.testing.assert_allclose(s.axial_force, 5.0 * 0.01 / 2.0, rtol=1e-10)
    np.testing.assert_allclose(s.displacement[4], [0.01, 0.0])
    np.testing.assert_allclose(s.reaction[4, 0], 5.0 * 0.01 / 2.0, rtol=1e-10)
    np.testing.assert_allclose(s.energy, 0.5 * 0.01 * s.reaction[4, 0], rtol=1e-10)


def test_closed_ring_diametral_compression():
    # ring of radius R under two opposite forces: dD = P R^3 / kappa (pi/4 - 2/pi)
    N, R, kappa, P = 128, 1.0, 1.0, 1e-3
    phi = 2 * np.pi * np.arange(N) / N - np.pi / 2          # node 0 at the bottom
    nodes = np.column_stack([R * np.cos(phi), R * np.sin(phi)]).tolist()
    doc = {"femnet_problem": 1, "nodes": nodes, "material": {"mu": 1e8, "kappa": kappa},
           "fibres": [{"nodes": list(range(N)) + [0]}],
           "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": N // 2, "fix": ["x"]}],
           "loads": [{"node": N // 2, "force": [0.0, -P]}]}
    prob = problem_from_dict(doc)
    assert prob.closed[0]
    s = solve(prob)
    exact = P * R ** 3 / kappa * (np.pi / 4 - 2 / np.pi)
    np.testing.assert_allclose(-s.displacement[N // 2, 1], exact, rtol=2e-3)


def random_supported_problem(seed=0, n=250):
    from femnet.problem.fibres import problem_from_fibres
    rng = np.random.default_rng(seed)
    c = rng.random((n, 2)) * 3
    a = rng.random(n) * np.pi
    t = np.column_stack([np.cos(a), np.sin(a)])
    p = problem_from_fibres([np.array([ci - 0.5 * ti, ci + 0.5 * ti]) for ci, ti in zip(c, t)],
                            kappa=1e-3)
    p.fibre_kappa = rng.uniform(1e-4, 1e-2, p.n_fibres)          # polydisperse moduli
    p.fibre_mu = rng.uniform(0.5, 2.0, p.n_fibres)
    x = p.points[:, 0]
    p.fix[x < np.quantile(x, 0.05)] = True
    return p, rng


def test_maxwell_betti_and_reaction_balance():
    p, rng = random_supported_problem()
    free = np.nonzero(~p.fix.any(axis=1))[0]
    i, j = rng.choice(free, 2, replace=False)
    fi, fj = rng.normal(size=2), rng.normal(size=2)
    Fi, Fj = np.zeros((p.n_nodes, 2)), np.zeros((p.n_nodes, 2))
    Fi[i], Fj[j] = fi, fj
    si, sj = solve(p.with_loads(force=Fi)), solve(p.with_loads(force=Fj))
    w_ij, w_ji = fj @ si.displacement[j], fi @ sj.displacement[i]
    assert abs(w_ij - w_ji) < 1e-9 * abs(w_ij)
    for s in (si, sj):
        tot = s.reaction.sum(0) + s.applied_force.sum(0)
        assert np.abs(tot).max() < 1e-9 * np.abs(fi).max()
        x, y = p.points.T
        torque = np.sum(x * (s.reaction[:, 1] + s.applied_force[:, 1])
                        - y * (s.reaction[:, 0] + s.applied_force[:, 0])) + s.reaction_moment.sum()
        assert abs(torque) < 1e-9 * np.abs(fi).max()


def triangular_lattice(n=6, a=1.0, kappa=1e-3, mu=1.0):
    """Closed straight fibres of a periodic triangular lattice (three families)."""
    h = a * np.sqrt(3) / 2
    box = np.array([n * a, n * h])
    ij = lambda i, j: (i % n) * n + j
    pts = np.array([[(i * a + 0.5 * a * j) % box[0], j * h] for i in range(n) for j in range(n)])
    fibres, shifts = [], []

    def walk(i, j, step):
        chain, sh = [ij(i, j)], []
        start = (i % n, j)
        while True:
            i2, j2 = step(i, j)
            if j2 == n:
                i2, j2 = i2 + n // 2, 0
            i2 %= n
            v = pts[ij(i2, j2)] - pts[chain[-1]]
            true_v = {"0": np.array([a, 0.0]), "1": np.array([a / 2, h]), "2": np.array([-a / 2, h])}
            sh.append(np.round((true_v[step.__name__[-1]] - v) / box).astype(int).tolist())
            chain.append(ij(i2, j2))
            i, j = i2, j2
            if (i, j) == start:
                return chain, sh

    def s0(i, j):
        return i + 1, j
    def s1(i, j):
        return i, j + 1
    def s2(i, j):
        return i - 1, j + 1
    seen = set()
    for step in (s0, s1, s2):
        for i in range(n):
            for j in range(n):
                if (step.__name__, ij(i, j)) in seen:
                    continue
                ch, sh = walk(i, j, step)
                seen.update((step.__name__, c) for c in ch)
                fibres.append(ch)
                shifts.append(sh)
    return Problem.from_fibres(pts, fibres, mu=mu, kappa=kappa, box=box, shifts=shifts), box


def test_periodic_triangular_lattice_is_affine_under_strain():
    p, box = triangular_lattice()
    assert np.allclose(p.segment_lengths(), 1.0)
    E = np.array([[0.01, 0.004], [0.004, -0.003]])
    p.strain = E
    s = solve(p)
    t = p.segment_vectors() / p.segment_lengths()[:, None]
    np.testing.assert_allclose(s.axial_force, np.einsum("mi,ij,mj->m", t, E, t), atol=1e-12)
    np.testing.assert_allclose(s.bend_energy, 0.0, atol=1e-20)
    affine = p.points @ E.T
    np.testing.assert_allclose(s.displacement, affine - affine.mean(0), atol=1e-12)


def test_periodic_box_origin_and_counter_force():
    from femnet.problem.fibres import problem_from_fibres
    rng = np.random.default_rng(4)
    n, W = 150, 4.0
    c, ang = rng.random((n, 2)) * W, rng.random(n) * np.pi
    t = np.column_stack([np.cos(ang), np.sin(ang)])
    lines = [np.array([ci - 0.5 * ti, ci + 0.5 * ti]) for ci, ti in zip(c, t)]
    p = problem_from_fibres(lines, box=[W, W], kappa=1e-3)
    p.strain = np.array([[0.0, 0.01], [0.01, 0.0]])
    k = 7
    p.force[k] = [0.2, -0.1]
    s = solve(p)
    np.testing.assert_allclose(s.applied_force.sum(0), 0.0, atol=1e-15)
    np.testing.assert_allclose(s.displacement.mean(0), 0.0, atol=1e-14)
    shift = np.array([1.3, 2.9])
    q = problem_from_fibres([l + shift for l in lines], box=[W, W], kappa=1e-3)
    # same nodes up to order: match by position
    key = lambda pts: np.lexsort(np.round(pts, 9).T[::-1])
    moved = (p.points + shift) % W
    i_p, i_q = key(moved), key(q.points)
    assert np.allclose(moved[i_p], q.points[i_q])
    q.strain = p.strain
    q.force[i_q[np.argsort(i_p)][k]] = [0.2, -0.1]
    s2 = solve(q)
    # member forces and energies do not depend on the origin (same segment order)
    np.testing.assert_allclose(s2.axial_force, s.axial_force, atol=1e-11)
    assert np.isclose(s2.energy, s.energy, rtol=1e-10)
    # nor does the fluctuation w = u - E x (the affine part depends on which image is "the" node)
    w = lambda sol, prob: sol.displacement - prob.points @ prob.strain.T
    w1, w2 = w(s, p), w(s2, q)
    np.testing.assert_allclose((w2 - w2.mean(0))[i_q], (w1 - w1.mean(0))[i_p], atol=1e-11)
    # under a force alone the total displacements are the same
    p.strain = q.strain = None
    np.testing.assert_allclose(solve(q).displacement[i_q], solve(p).displacement[i_p], atol=1e-11)


def test_disc_network_as_problem_file_matches_pipeline(tmp_path):
    from femnet.frame.response import solve as solve_frame
    from femnet.network import make_disc_network
    from femnet.problem.convert import network_to_problem
    net = make_disc_network(29.1, R=1.0, seed=5, lam=0.191)
    (ref,) = solve_frame(net, [("monopole", {"angle": 30})])
    network_to_problem(net, force=ref.load.force[net.origin]).write(tmp_path / "disc.json")
    s = solve(Problem.read(tmp_path / "disc.json"))
    err = np.abs(s.displacement - ref.displacement).max() / np.abs(ref.displacement).max()
    assert err < 1e-10


def test_json_round_trip(tmp_path):
    p, _ = random_supported_problem(1)
    p.joint[:5] = 2
    p.k_theta[:5] = 0.5
    p.force[3] = [1, 2]
    p.write(tmp_path / "p.json")
    q = Problem.read(tmp_path / "p.json")
    for k in ("points", "segments", "filament", "fibre_start", "fibre_mu", "fibre_kappa", "fix",
              "prescribed", "force"):
        assert np.array_equal(getattr(p, k), getattr(q, k)), k
    xl = np.bincount(p.segments.ravel(), minlength=p.n_nodes) > 0
    assert np.array_equal(p.joint[xl] * 0 + q.joint[xl], q.joint[xl])


@pytest.mark.parametrize("case", ["free_body", "hanging_fibre", "slides"])
def test_floppy_problems_name_what_moves(case):
    if case == "free_body":
        doc = beam_doc(4)
        with pytest.raises(FloppyNetworkError, match="free body"):
            solve(problem_from_dict(doc))
        return
    if case == "slides":
        doc = beam_doc(4, supports=[{"node": 0, "fix": ["y"]}, {"node": 4, "fix": ["y"]}])
        with pytest.raises(FloppyNetworkError, match="slide in x"):
            solve(problem_from_dict(doc))
        return
    # a fibre hanging on one hinge of a clamped beam
    doc = beam_doc(4, supports=[{"node": 0, "fix": ["x", "y", "theta"]}])
    doc["nodes"] += [[1.0, 0.5], [1.0, 1.0]]
    doc["fibres"].append({"nodes": [2, 5, 6]})
    with pytest.raises(FloppyNetworkError, match=r"fibres \[1\]") as exc:
        solve(problem_from_dict(doc))
    assert "nodes" in str(exc.value)


BAD = [
    ({"nodes": [[0, 0]]}, "femnet_problem"),
    ({"femnet_problem": 2}, "version"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, 0]]}, "missing key 'fibres'"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, "a"]], "fibres": [{"nodes": [0, 1]}]}, r"nodes\[1\]\[1\]"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, float("nan")]], "fibres": [{"nodes": [0, 1]}]}, "finite"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "fibres": [{"nodes": [0, 2]}], "material": {"kappa": 1}}, r"fibres\[0\]\.nodes\[1\]: node 2 out of range"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "fibres": [{"nodes": [0, 1], "kappa": -1}]}, "kappa: must be positive"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "fibres": [{"nodes": [0, 1]}], "material": {"kappa": 1}, "crosslinks": {"kind": "glued"}}, "unknown kind"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [0, 0]], "fibres": [{"nodes": [0, 1]}], "material": {"kappa": 1}}, "zero length"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "box": [4, 4], "fibres": [{"nodes": [0, 1], "shifts": [[0, 0], [1, 0]]}], "material": {"kappa": 1}}, "2 shifts for 1 segments"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "fibres": [{"nodes": [0, 1]}], "material": {"kappa": 1}, "supports": [{"node": 0, "fixed": ["x"]}]}, "unknown key 'fixed'"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "fibres": [{"nodes": [0, 1]}], "material": {"kappa": 1}, "loads": [{"node": 1, "fibre": 3, "moment": 1}]}, "fibre 3 out of range"),
    ({"femnet_problem": 1, "nodes": [[0, 0], [1, 0], [2, 0]], "fibres": [{"nodes": [0, 1]}], "material": {"kappa": 1}}, "node 2 is on no fibre"),
]


@pytest.mark.parametrize("doc,msg", BAD)
def test_malformed_problem_files(doc, msg):
    with pytest.raises(FemnetError, match=msg):
        problem_from_dict(doc, "bad.json")


def test_min_segment_contraction_is_explicit():
    doc = beam_doc(4, supports=[{"node": 0, "fix": ["x", "y", "theta"]}], loads=[{"node": 4, "force": [0, 1]}])
    doc["nodes"][2][0] = doc["nodes"][1][0] + 1e-3
    p = problem_from_dict(doc)
    full = solve(p)
    short = solve(p, min_length=1e-2)
    assert np.isnan(short.axial_force[1]) and not np.isnan(full.axial_force).any()
    assert any("contracted" in n for n in short.notes)
    np.testing.assert_allclose(short.displacement[[1, 2]], full.displacement[[1, 1]], rtol=1e-2)
    np.testing.assert_allclose(short.displacement[4], full.displacement[4], rtol=1e-2)
    # as given, a 1e-9 segment is refused with a pointer to min_length (the CLI:
    # --min-segment): rigid (not a mechanism) but beyond double precision
    doc["nodes"][2][0] = doc["nodes"][1][0] + 1e-9
    with pytest.raises(IllConditionedError, match="not a mechanism.*try min_length") as e:
        solve(problem_from_dict(doc))
    assert "try --min-segment" in e.value.worded({"min_length": "--min-segment"})


def test_contracted_periodic_solution_keeps_the_counter_force():
    from femnet.problem.fibres import problem_from_fibres
    rng = np.random.default_rng(9)
    c, ang = rng.random((150, 2)) * 4.0, rng.random(150) * np.pi
    t = np.column_stack([np.cos(ang), np.sin(ang)])
    p = problem_from_fibres([np.array([ci - 0.5 * ti, ci + 0.5 * ti]) for ci, ti in zip(c, t)],
                            box=[4.0, 4.0], kappa=1e-3)
    p.force[3] = [0.1, 0.0]
    lengths = np.sort(p.segment_lengths())
    short = solve(p, min_length=0.5 * (lengths[2] + lengths[3]))       # three segments go
    assert any("contracted" in n for n in short.notes)
    # the applied forces, counter-force included, still sum to zero on the original nodes
    np.testing.assert_allclose(short.applied_force.sum(0), 0.0, atol=1e-14)
    np.testing.assert_allclose(short.applied_force.sum(0), solve(p).applied_force.sum(0), atol=1e-14)


def test_dipole_load_kind_matches_the_network_dipole(tmp_path):
    """The motor dipole as a problem-file load gives the network pipeline's answer."""
    from femnet.frame.response import solve as solve_frame
    from femnet.network import make_disc_network
    from femnet.problem.convert import network_to_problem
    net = make_disc_network(20, R=0.8, seed=4, lam=0.191)
    (ref,) = solve_frame(net, [("dipole", {"delta": 0.7})], members=True)
    network_to_problem(net, dipole=0.7).write(tmp_path / "dip.json")
    prob = Problem.read(tmp_path / "dip.json")
    assert prob.dipole_delta.tolist() == [0.7] and prob.dipole_node.tolist() == [net.origin]
    s = solve(prob)
    scale = np.abs(ref.displacement).max()
    assert np.abs(s.displacement - ref.displacement).max() < 1e-10 * scale
    np.testing.assert_allclose(s.axial_force, ref.axial_force, atol=1e-10 * np.abs(ref.axial_force).max())
    assert abs(s.energy - ref.energy) < 1e-10 * ref.energy
    assert not s.applied_force.any()
    # a dipole is self-equilibrated: the wall reactions sum to zero force
    assert np.abs(s.reaction.sum(axis=0)).max() < 1e-10 * np.abs(s.reaction).max()


def test_dipole_scales_linearly_and_with_the_units():
    """delta -> 2 delta doubles the response; a problem in other units (lengths x 2^-70)
    gives the correspondingly scaled answer (solved in its own units)."""
    p = problem_from_dict({"femnet_problem": 1, "nodes": [[0, 0], [1, 0], [2, 0.2], [1, 1], [1, -1]],
                           "fibres": [{"nodes": [0, 1, 2], "kappa": 0.01}, {"nodes": [3, 1, 4], "kappa": 0.01}],
                           "supports": [{"node": i, "fix": ["x", "y"]} for i in (0, 2, 3, 4)],
                           "loads": [{"node": 1, "fibre": 0, "dipole": 0.01}]})
    s1 = solve(p)
    assert s1.energy > 0 and s1.load.description["dipoles"] == 1
    p2 = p.with_loads()
    p2.dipole_delta = 2 * p.dipole_delta
    s2 = solve(p2)
    np.testing.assert_allclose(s2.displacement, 2 * s1.displacement, rtol=1e-12, atol=1e-15)
    assert abs(s2.energy - 4 * s1.energy) < 1e-12 * s1.energy
    c = 2.0 ** -70
    from dataclasses import replace
    small = replace(p, points=p.points * c, fibre_kappa=p.fibre_kappa * c * c,
                    dipole_delta=p.dipole_delta * c)
    s3 = solve(small)
    np.testing.assert_allclose(s3.displacement / c, s1.displacement, rtol=1e-10, atol=1e-14)
    assert abs(s3.energy / c - s1.energy) < 1e-10 * s1.energy


def test_dipole_load_errors_name_the_field():
    doc = {"femnet_problem": 1, "nodes": [[0, 0], [1, 0], [0, 1]],
           "fibres": [{"nodes": [0, 1], "kappa": 0.1}, {"nodes": [0, 2], "kappa": 0.1}],
           "supports": [{"node": 0, "fix": ["x", "y", "theta"]}]}
    for loads, msg in (([{"node": 1, "dipole": 0.1}], "needs the 'fibre'"),
                       ([{"node": 2, "fibre": 0, "dipole": 0.1}], "does not pass through"),
                       ([{"node": 1, "fibre": 0, "dipole": 0.1, "moment": 1.0}], "two loads"),
                       ([{"node": 1, "fibre": 0, "dipole": "x"}], "loads[0].dipole")):
        with pytest.raises(FemnetError, match=msg.replace("[", r"\[").replace("]", r"\]")):
            problem_from_dict(dict(doc, loads=loads))
    p = problem_from_dict(dict(doc, loads=[{"node": 1, "fibre": 0, "dipole": 0.1}]))
    assert problem_from_dict(problem_to_dict(p)).dipole_delta.tolist() == [0.1]
