"""Segments that buckle between crosslinks: the beam-column element, subdivision,
bifurcations found (not stepped over) and the elastica post-buckling branch."""

import json

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from femnet.cli import main
from femnet.errors import FemnetError, FloppyNetworkError
from femnet.nonlinear.corotational import Frame
from femnet.nonlinear.newton import NewtonOptions
from femnet.nonlinear.segments import segment_counts, subdivide
from femnet.nonlinear.solve import solve_nonlinear

PE = np.pi ** 2            # pinned-pinned Euler load of a unit segment, kappa = 1


def single_segment(clamped, mu=1e9):
    """One unit segment along x, ``a`` fixed; ``b`` free along x only; end rotations
    free (pinned-pinned) or fixed (clamped-clamped)."""
    if clamped:
        return Frame([[1.0, 0.0]], [[-1, -1, -1, 0, -1, -1]], mu, 1.0, 1)
    return Frame([[1.0, 0.0]], [[-1, -1, 0, 1, -1, 2]], mu, 1.0, 3)


def critical_load(frame, K):
    """Lowest compressive end load at which the tangent of the straight, uniformly
    shortened state of ``frame`` split into ``K`` elements becomes singular."""
    sub = subdivide(frame, [K]).frame
    # arc position of every element end (elements of the one segment are in order)
    s = np.concatenate([[0.0], np.cumsum(sub.l0)])
    ends = np.column_stack([s[:-1], s[1:]])

    def min_eig(P):
        x = np.zeros(sub.n_dof)
        for end, col in ((0, 0), (1, 3)):
            d = sub.edofs[:, col]
            x[d[d >= 0]] = -P / sub.mu[0] * ends[d >= 0, end]
        return np.linalg.eigvalsh(sub.tangent(sub.state(x, 0.0)).csr().toarray())[0]

    return brentq(min_eig, 0.5 * PE, 6 * PE, xtol=1e-13)


def test_one_element_buckles_at_the_beam_column_load_12_kappa_over_l2():
    # the cubic with its consistent geometric stiffness: exactly 12 kappa / l^2
    # (up to the 1e-9 axial shortening of mu = 1e9)
    assert abs(critical_load(single_segment(False), 1) / 12.0 - 1) < 1e-7


@pytest.mark.parametrize("clamped, Ks, exact", [(False, (2, 4, 8), PE), (True, (4, 8, 16), 4 * PE)])
def test_segment_euler_load_converges_at_fourth_order(clamped, Ks, exact):
    err = np.array([critical_load(single_segment(clamped), K) / exact - 1 for K in Ks])
    assert np.all(err > 0)                                   # discretisations are stiffer
    rates = np.log(err[:-1] / err[1:]) / np.log(2.0)
    assert np.all(rates > 3.7), rates                         # h^4, not the h^2 of a string
    assert err[1] < 1e-2                                      # 4 elements (pinned) / 8 (clamped)


def pushed_segment(factor, clamped=False):
    """A segment loaded by a dead compressive end force ``factor`` times its Euler load
    (``solve_nonlinear`` arguments)."""
    fr0 = single_segment(clamped, mu=1e6)
    load = factor * PE * (4 if clamped else 1)
    f = np.zeros(fr0.n_dof)
    f[0 if clamped else 1] = -load
    fr = Frame(fr0.vectors, fr0.edofs, fr0.mu, fr0.kappa, fr0.n_dof, f=f)
    trans = np.array([[-1, -1], [0 if clamped else 1, -1]])
    return fr, [[0, 1]], trans


@pytest.mark.parametrize("clamped", [False, True])
def test_a_segment_pushed_past_its_euler_load_buckles_at_it(clamped):
    """Default ``auto``: the one-element path would go straight through 1.1 P_E (its own
    buckling load is 1.22 P_E), so the segment is split, the bifurcation located within
    1e-4 of the Euler load of the axially compliant segment (shortened by P / mu = 1e-5
    .. 4e-5) and the stable branch followed: the end shortening of the elastica (pinned,
    or clamped-clamped: the pinned one of half the length) within 1e-3."""
    fr, nodes, trans = pushed_segment(1.1, clamped)
    out = solve_nonlinear(fr, nodes, trans, steps=10)
    lam = float(out["convergence"].split("bifurcation at load factor ")[1].split()[0].rstrip(",:"))
    load = 1.1 * PE * (4 if clamped else 1)
    assert abs(lam * 1.1 * (1 - load / 1e6) - 1) < 1e-4
    short = -out["x"][0 if clamped else 1] - load / 1e6
    assert abs(short / (2 * (1 - ellipe(M11) / ellipk(M11))) - 1) < 1e-3
    assert "stable branch followed" in out["convergence"] and np.all(out["path_negative"] == 0)


#: elastica parameter m = k^2 at 1.1 P_E: (2 K(m) / pi)^2 = 1.1
M11 = brentq(lambda m: (2 * ellipk(m) / np.pi) ** 2 - 1.1, 1e-14, 1 - 1e-12)


def test_fixed_one_element_says_its_buckling_is_not_resolved():
    fr, nodes, trans = pushed_segment(1.1)
    out = solve_nonlinear(fr, nodes, trans, steps=10, segment_elements=1)
    assert abs(out["axial_force"][0] + 1.1 * PE) < 1e-6 * PE          # straight, as asked
    assert "WARNING: 1 segments were compressed" in out["convergence"]
    assert "the element count limits the answer" in out["convergence"]
    assert out["segment_elements"].tolist() == [1]


def test_below_the_euler_load_auto_keeps_one_element_and_one_path():
    fr, nodes, trans = pushed_segment(0.2)
    out = solve_nonlinear(fr, nodes, trans, steps=2)
    assert out["segment_elements"].tolist() == [1]
    assert "auto: 0 re-splits" in out["convergence"] and "WARNING" not in out["convergence"]


def column(delta, K, mu=1e7, imperfection=1e-6):
    """Pinned-pinned column of two unit-half segments, the roller end moved by
    ``-delta`` (displacement control), a lateral imperfection (times P_E) at the middle."""
    ed = np.array([[-1, -1, 0, 1, 2, 3], [1, 2, 3, -1, -1, 4]])
    d0 = np.zeros((2, 6))
    d0[1, 3] = -delta
    f = np.zeros(5)
    f[2] = imperfection * PE
    fr = Frame([[0.5, 0.0], [0.5, 0.0]], ed, mu, 1.0, 5, d0=d0, f=f)
    trans = np.array([[-1, -1], [1, 2], [-1, -1]])
    return solve_nonlinear(fr, [[0, 1], [1, 2]], trans, steps=20, node_d0=[[0, 0], [0, 0], [-delta, 0]],
                           options=NewtonOptions(on_indefinite="shift"), segment_elements=K)


def elastica(shortening):
    """Inextensible pinned-pinned elastica: ``(P / P_E, parameter m = k^2)`` at end
    shortening ``shortening / L = 2 (1 - E(k) / K(k))``; ``P / P_E = (2 K(k) / pi)^2``."""
    m = brentq(lambda m: 2 * (1 - ellipe(m) / ellipk(m)) - shortening, 1e-14, 1 - 1e-12)
    return (2 * ellipk(m) / np.pi) ** 2, m


@pytest.mark.parametrize("delta", [0.1, 0.5, 1.0])
def test_post_buckling_follows_the_elastica(delta):
    errs = []
    for K in (4, 8):
        out = column(delta, K)
        P = -out["reaction"][2, 0]
        # the axial compliance shortens the column by ~P / mu: the bending part is the rest
        exact, m = elastica(delta - P / 1e7)
        errs.append(abs(P / PE / exact - 1))
        theta0 = 2 * np.arcsin(np.sqrt(m))                    # end rotation of the elastica
        assert abs(abs(out["rotation"][0, 0]) - theta0) < 1e-3
    assert errs[1] < 2e-5 and errs[1] < errs[0]


def test_subdivision_is_exact_for_a_linear_end_loaded_cantilever():
    """The cubic is the exact Euler-Bernoulli solution of an end-loaded beam: a
    subdivided cantilever under a small tip load has tip deflection P L^3 / (3 kappa);
    reactions and energies map back to the original segment."""
    P = 1e-7
    f = np.array([0.0, P, 0.0])
    fr = Frame([[1.0, 0.0]], [[-1, -1, -1, 0, 1, 2]], 1e3, 1.0, 3, f=f)
    for K in (1, 3):
        out = solve_nonlinear(fr, [[0, 1]], [[-1, -1], [0, 1]], steps=1, segment_elements=K)
        assert abs(out["displacement"][1, 1] / (P / 3) - 1) < 1e-6
        np.testing.assert_allclose(out["reaction"][0], [0.0, -P], atol=1e-12 * P + 1e-20)
        W = out["stretch_energy"].sum() + out["bend_energy"].sum()
        assert abs(W / (0.5 * P * out["displacement"][1, 1]) - 1) < 1e-6
        assert out["x_interior"].shape == (3 * (K - 1),)


def test_subdivision_keeps_the_dofs_and_moves_imposed_displacements_to_the_ends():
    rng = np.random.default_rng(0)
    e = 3
    fr = Frame(rng.standard_normal((e, 2)), [[-1, -1, 0, 1, 2, 3], [1, 2, 3, 4, 5, 6], [4, 5, 6, -1, -1, -1]],
               1.0, 0.1, 7, d0=rng.standard_normal((e, 6)), f=rng.standard_normal(7))
    sub = subdivide(fr, [2, 1, 3])
    s = sub.frame
    assert s.n_dof == 7 + 3 * 3 and len(s.l0) == 6
    np.testing.assert_array_equal(sub.parent, [0, 0, 1, 2, 2, 2])
    np.testing.assert_allclose(sub.segment_sum(s.l0), fr.l0)
    # the chain of elements of each segment joins its two original ends
    np.testing.assert_array_equal(s.edofs[sub.first, :3], fr.edofs[:, :3])
    np.testing.assert_array_equal(s.edofs[sub.last, 3:], fr.edofs[:, 3:])
    np.testing.assert_array_equal(s.edofs[:-1, 3:][sub.parent[:-1] == sub.parent[1:]],
                                  s.edofs[1:, :3][sub.parent[:-1] == sub.parent[1:]])
    np.testing.assert_allclose(sub.segment_end_forces(s.d0), fr.d0)
    assert np.all(s.d0[np.setdiff1d(np.arange(6), sub.first), :3] == 0)
    # rigid motion of the refined frame costs nothing; the loaded state is the
    # gradient of the energy (interior dofs included)
    x = np.zeros(s.n_dof)
    assert abs(s.energy(x, 0.0)[0]) == 0.0


@pytest.mark.parametrize("bad", [0, -1, 1.5, "three", True])
def test_bad_segment_elements_is_a_femnet_error(bad):
    fr = single_segment(False)
    with pytest.raises(FemnetError, match="segment_elements"):
        segment_counts(fr, bad)


def test_cli_pushed_column_buckles_and_says_where(tmp_path, capsys):
    """``femnet solve --nonlinear`` on a pinned-pinned column (one segment) loaded to
    1.1 P_E: the bifurcation is named in the notes and the stable branch written;
    a bad element count is one error line naming the flag."""
    prob = {"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "fibres": [{"nodes": [0, 1]}],
            "material": {"mu": 1e6, "kappa": 1.0},
            "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": 1, "fix": ["y"]}],
            "loads": [{"node": 1, "force": [-1.1 * PE, 0]}]}
    path = tmp_path / "col.json"
    path.write_text(json.dumps(prob))
    out = tmp_path / "sol.npz"
    assert main(["solve", str(path), "--nonlinear", "-o", str(out)]) == 0
    assert "bifurcation at load factor 0.9" in capsys.readouterr().out
    with np.load(out, allow_pickle=False) as z:
        short = 2 * (1 - ellipe(M11) / ellipk(M11))                        # the elastica's
        assert str(z["status"]) == "ok" and abs(-z["displacement"][1, 0] / short - 1) < 1e-3
    out.unlink()
    assert main(["solve", str(path), "--nonlinear", "--segment-elements", "0", "-o", str(out)]) == 2
    assert "--segment-elements" in capsys.readouterr().err
    assert not out.exists()


def test_map_state_carries_a_state_to_a_finer_split_exactly_where_nodes_are_shared():
    from femnet.nonlinear.segments import map_state
    rng = np.random.default_rng(4)
    fr = Frame([[1.0, 0.2], [0.3, -0.9]], [[-1, -1, 0, 1, 2, 3], [1, 2, 3, 4, 5, 6]], 1.0, 0.01, 7,
               d0=np.concatenate([0.01 * rng.standard_normal((2, 3)), np.zeros((2, 3))], axis=1))
    coarse, fine = subdivide(fr, [2, 1]), subdivide(fr, [4, 2])
    x = 0.05 * rng.standard_normal(coarse.frame.n_dof)
    y = map_state(coarse, fine, x, 0.7)
    assert np.array_equal(y[:7], x[:7])
    # the coarse interior node of segment 0 is the fine one in the middle
    mid_c = coarse.frame.edofs[coarse.first[0], 3:]
    mid_f = fine.frame.edofs[fine.first[0] + 1, 3:]
    np.testing.assert_allclose(y[mid_f], x[mid_c], atol=1e-14)
    # the same split is the identity
    np.testing.assert_allclose(map_state(coarse, coarse, x, 0.7), x, atol=1e-14)
    # small deformations: the fine frame stores the coarse cubics' energy (to the
    # order of the neglected corotational terms)
    z = 1e-4 * rng.standard_normal(coarse.frame.n_dof)
    Ec, Ef = coarse.frame.energy(z, 0.0)[0], fine.frame.energy(map_state(coarse, fine, z, 0.0), 0.0)[0]
    assert abs(Ef / Ec - 1) < 1e-3


def test_auto_shear_curve_is_within_one_percent_of_every_segment_split():
    """The adaptive default against every segment split into as many elements as
    ``auto`` splits one into (``SHEAR_ELEMENTS``; a small, sparse network whose segments
    buckle and stiffen: L/l_c = 12, lambda/L = 0.191, box 2.1)."""
    from femnet.bench.nonlinear import curve_errors
    from femnet.nonlinear.segments import SHEAR_ELEMENTS
    from femnet.nonlinear.shear import shear_run, strain_steps
    strains = strain_steps(0.3, 6, "log", 1e-3)
    K = SHEAR_ELEMENTS
    runs = {k: shear_run(12.0, (2.1, 2.1), 1, strains, lam=0.191, segment_elements=k) for k in (1, K, "auto")}
    assert all(r.valid for r in runs.values())
    err_auto = curve_errors(runs["auto"].values, runs[K].values, strains)
    err_one = curve_errors(runs[1].values, runs[K].values, strains)
    assert max(err_auto.values()) < 0.01, err_auto
    assert max(err_one.values()) > 0.03                         # one element per segment is not
    assert runs[1].n_elements < runs["auto"].n_elements < runs[K].n_elements


def test_no_element_shorter_than_the_bending_length_and_bars_stay_whole():
    from femnet.nonlinear.segments import max_elements
    # l_b = 0.01: a unit segment takes up to 100 elements, a 1e-6 one and a bar (kappa 0) one
    fr = Frame([[1.0, 0.0], [1e-6, 0.0], [0.5, 0.0]], np.arange(18).reshape(3, 6), 1.0, [1e-4, 1e-4, 0.0], 18)
    assert max_elements(fr).tolist() == [100, 1, 1]
    assert segment_counts(fr, 8).tolist() == [8, 1, 1]
    assert segment_counts(fr, "auto").tolist() == [1, 1, 1]


def test_minimisation_steps_off_the_straight_saddle_onto_the_buckled_branch():
    """No imperfection: the straight column stays an equilibrium past P_E (a saddle).
    The minimisation must not stop there: it leaves along the negative curvature
    and lands on the elastica."""
    out = column(0.1, 4, imperfection=0.0)
    P = -out["reaction"][2, 0]
    exact, _ = elastica(0.1 - P / 1e7)
    assert abs(P / PE / exact - 1) < 1e-4                # straight would carry mu * 0.1 = 1e6
    assert abs(out["displacement"][1, 1]) > 0.19         # the middle moved out by ~0.195


def test_a_saddle_the_minimisation_cannot_leave_fails_with_the_bracket(monkeypatch):
    """Where stepping off a saddle does not help (here the step is disabled), the
    straight column past P_E must not come back as the answer after the allowed
    escapes: the step fails as singular and the failing load is bracketed."""
    import femnet.nonlinear.newton as nm
    monkeypatch.setattr(nm, "_off_saddle", lambda frame, tangent, x, st, lam: x)
    with pytest.raises(FloppyNetworkError, match="saddle") as exc:
        column(0.1, 4, imperfection=0.0)
    assert exc.value.load_factor < exc.value.load_factor_failed
