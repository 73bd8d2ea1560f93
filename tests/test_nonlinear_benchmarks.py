"""The nonlinear benchmarks with the defaults (``segment_elements="auto"``: the error
estimate refines, stability tracked, the stable branch followed), each against an
independent reference: the elastica (closed form or shooting, tests/independent_elastica.py),
the extensible Euler load of a truss bar.  Every case gives the reference answer or a
refusal that names the cause."""

import json

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from femnet.cli import main
from femnet.errors import FloppyNetworkError
from femnet.io.problemfile import problem_from_dict
from femnet.nonlinear.problem import solve_problem_nonlinear

from independent_elastica import LEE, LEE_LIMIT, lee_limit
from test_nonlinear import elastica_tip

PE = np.pi ** 2                 # pinned Euler load of a unit column, kappa = 1


def cantilever(P, mu=1e6):
    """One segment clamped at node 0, a dead load ``P`` down at the tip (mu L^2 / kappa = mu)."""
    return {"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "fibres": [{"nodes": [0, 1]}],
            "material": {"mu": mu, "kappa": 1.0}, "supports": [{"node": 0, "fix": ["x", "y", "theta"]}],
            "loads": [{"node": 1, "force": [0.0, -P]}]}


def column(ratio, segments=1, mu=1e6):
    """A perfect pinned-pinned column of ``segments`` segments on one fibre, end load
    ``ratio`` P_E (node 0 pinned, the last node on a roller)."""
    n = segments
    return {"femnet_problem": 1, "nodes": [[i / n, 0] for i in range(n + 1)],
            "fibres": [{"nodes": list(range(n + 1))}], "material": {"mu": mu, "kappa": 1.0},
            "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": n, "fix": ["y"]}],
            "loads": [{"node": n, "force": [-ratio * PE, 0.0]}]}


def elastica_shortening(ratio):
    """End shortening / L of the inextensible pinned elastica at ``ratio`` P_E."""
    m = brentq(lambda m: (2 * ellipk(m) / np.pi) ** 2 - ratio, 1e-14, 1 - 1e-12)
    return 2 * (1 - ellipe(m) / ellipk(m))


def solve(doc, **kw):
    return solve_problem_nonlinear(problem_from_dict(doc), **kw)


@pytest.mark.parametrize("P, tip", [(1, (-0.056433, -0.301721, -0.461352)),
                                    (3, (-0.254420, -0.603253, -0.986017)),
                                    (10, (-0.554996, -0.810609, -1.430286))])
def test_one_segment_cantilever_reaches_the_elastica(P, tip):
    """The issue's failing case (a split carried the state along the chord, not the
    cubic): every component within 1e-3 relative; the reference values are the
    shooting elastica's."""
    ux, uy, th = elastica_tip(P)
    np.testing.assert_allclose([ux, -uy, -th], tip, atol=1e-6)
    sol, path = solve(cantilever(P))
    got = np.array([*sol.displacement[1], sol.rotation[0, 1]])
    assert np.all(np.abs(got / np.array(tip) - 1) < 1e-3), got
    assert path["path_error"][-1] <= 2.5e-4 and sol.status == "ok"


@pytest.mark.parametrize("segments", [1, 4])
@pytest.mark.parametrize("ratio", [1.05, 1.5, 2.0])
def test_perfect_column_buckles_onto_the_elastica_in_load_control(ratio, segments):
    """A straight column has no bending to estimate: the bifurcation is found by the
    inertia of the tangent, located within 1e-4 of the (axially shortened) Euler load,
    the stable branch followed, and the end shortening is the elastica's within 1e-3."""
    sol, path = solve(column(ratio, segments))
    short = -sol.displacement[-1, 0]
    assert abs(short / elastica_shortening(ratio) - 1) < 1e-3, short
    note = next(n for n in sol.notes if "geometrically nonlinear" in n)
    lam_c = float(note.split("bifurcation at load factor ")[1].split()[0].rstrip(",:"))
    assert abs(lam_c * ratio - 1) < 1e-4 and "stable branch followed" in note
    assert np.all(path["path_negative"] == 0) and sol.status == "ok"


@pytest.mark.slow
@pytest.mark.parametrize("segments", [1, 4])
@pytest.mark.parametrize("ratio", [1.05, 1.5, 2.0])
def test_perfect_column_buckles_onto_the_elastica_in_arc_length(ratio, segments):
    sol, path = solve(column(ratio, segments), arc_length=True)
    assert abs(-sol.displacement[-1, 0] / elastica_shortening(ratio) - 1) < 1e-3
    # (at 1.05 P_E the bifurcation falls in the last stretch, landed in load control)
    assert "bifurcated branch followed (the load rises on it" in str(sol.notes) \
        or "stable branch followed" in str(sol.notes)
    assert path["path_load"][-1] == 1.0 and np.all(path["path_negative"] == 0)


def test_column_in_arc_length_takes_the_bifurcated_branch():
    sol, path = solve(column(1.5), arc_length=True)
    assert abs(-sol.displacement[-1, 0] / elastica_shortening(1.5) - 1) < 1e-3
    assert "bifurcated branch followed (the load rises on it" in str(sol.notes)


def test_imperfect_fibre_that_buckles_across_its_segments():
    """The issue's case: one fibre, nodes (0, 0), (0.5, 1e-5), (1, 0) (two segments), kappa
    1e-3, mu 1e3, load 1.05 P_E: the elements stayed [1, 1] and the shortening was 18 %
    short; the span of both segments is compressed past its Euler load and refined."""
    P = 1.05 * PE * 1e-3
    doc = {"femnet_problem": 1, "nodes": [[0, 0], [0.5, 1e-5], [1, 0]], "fibres": [{"nodes": [0, 1, 2]}],
           "material": {"mu": 1e3, "kappa": 1e-3},
           "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": 2, "fix": ["y"]}],
           "loads": [{"node": 2, "force": [-P, 0.0]}]}
    sol, path = solve(doc)
    assert abs(-sol.displacement[2, 0] / elastica_shortening(1.05) - 1) < 1e-3
    assert np.all(path["segment_elements"] >= 2)


def lee_doc(P):
    return {"femnet_problem": 1, "nodes": [[0, 0], [0, 120], [24, 120], [120, 120]],
            "fibres": [{"nodes": [0, 1]}, {"nodes": [1, 2, 3]}],
            "material": {"mu": LEE["EA"], "kappa": LEE["EI"]}, "crosslinks": {"kind": "welded"},
            "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": 3, "fix": ["x", "y"]}],
            "loads": [{"node": 2, "force": [0.0, -P]}]}


def test_lee_frame_limit_load():
    """Lee's frame under twice its limit load: load control stops at the limit point and
    names it; arc length traces the snap-back and locates it within 2e-4 (to 1e-5) of the
    shooting elastica's limit load; the path ends stable."""
    with pytest.raises(FloppyNetworkError, match="limit point") as info:
        solve(lee_doc(2.0))
    assert abs(2.0 * info.value.load_factor / LEE_LIMIT - 1) < 2e-3
    sol, path = solve(lee_doc(2.0), arc_length=True)
    note = str(sol.notes)
    lam = float(note.split("limit point at load factor ")[1].split(":")[0])
    assert abs(2.0 * lam / LEE_LIMIT - 1) < 2e-4
    assert np.any(path["path_negative"] > 0) and path["path_negative"][-1] == 0 and sol.status == "ok"


@pytest.mark.slow
def test_lee_reference_by_shooting():
    assert abs(lee_limit() - LEE_LIMIT) < 1e-7


# a shallow two-bar truss whose bars buckle before it snaps
TA, TH, TMU = 1.0, 0.2, 1.0


def truss_reference():
    """``(P_lim straight bars, lam_b, kappa)``: the limit load of the pin-jointed truss of
    straight bars, the load factor (of that load) at which the bars reach their
    extensible Euler load ``C (1 - C / mu) = pi^2 kappa / l0^2`` (the load falls on the
    buckled branch: the limit), for bars with ``kappa`` such that pi^2 kappa / l0^2 is
    0.45 of the bar force at the straight limit."""
    from scipy.optimize import minimize_scalar
    l0 = np.hypot(TA, TH)

    def straight(w):
        l = np.hypot(TA, TH - w)
        N = TMU * (l - l0) / l0
        return -2 * N * (TH - w) / l, N
    r = minimize_scalar(lambda w: -straight(w)[0], bounds=(0, TH), method="bounded", options=dict(xatol=1e-13))
    P_lim, N_lim = straight(r.x)
    kappa = 0.45 * abs(N_lim) * l0 ** 2 / np.pi ** 2
    NE = np.pi ** 2 * kappa / l0 ** 2
    C = brentq(lambda C: C * (1 - C / TMU) - NE, 0, 0.5 * TMU)
    wb = brentq(lambda w: -straight(w)[1] - C, 0, r.x)
    return P_lim, straight(wb)[0] / P_lim, kappa


def truss_doc(P, kappa):
    return {"femnet_problem": 1, "nodes": [[-TA, 0], [TA, 0], [0, TH]],
            "fibres": [{"nodes": [0, 2]}, {"nodes": [1, 2]}], "material": {"mu": TMU, "kappa": kappa},
            "crosslinks": {"kind": "hinged"},
            "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": 1, "fix": ["x", "y"]}],
            "loads": [{"node": 2, "force": [0.0, -P]}]}


def test_truss_whose_bars_buckle_before_it_snaps():
    """The issue's case: the snap of straight bars was reported (a limit load 2.2x too
    high).  Under the straight-bar limit load, load control stops at the bars'
    bifurcation, within 1e-4 of their extensible Euler load, and says the load falls on
    the bifurcated branch; arc length follows that branch through the snap to the
    inverted truss, which is stable."""
    P_lim, lam_b, kappa = truss_reference()
    with pytest.raises(FloppyNetworkError, match="load falls on both sides") as info:
        solve(truss_doc(P_lim, kappa))
    assert abs(info.value.load_factor / lam_b - 1) < 1e-4
    sol, path = solve(truss_doc(P_lim, kappa), arc_length=True)
    note = str(sol.notes)
    lam = float(note.split("bifurcation at load factor ")[1].split(":")[0])
    assert abs(lam / lam_b - 1) < 1e-4 and "the load falls on it: unstable" in note
    assert -sol.displacement[2, 1] > 2 * TH and path["path_negative"][-1] == 0


@pytest.mark.parametrize("turns", [0.5, 1.0, 1.5])
def test_cantilever_rolled_up_by_an_end_moment(turns):
    """An end moment M = 2 pi turns kappa / L bends a cantilever into an arc of curvature
    M / kappa (half a circle, a full one, one and a half): the tip at (sin t / t - 1,
    (1 - cos t) / t) L and turned by t = M L / kappa, within the tolerance of the largest
    translation, with a few elements and no warning.  (Before, the end forces, zero but
    for the probe's own resolution, drove every estimate to 0.03-0.3 and the segment to
    512 elements with a warning.)"""
    t = 2 * np.pi * turns
    doc = {"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "fibres": [{"nodes": [0, 1]}],
           "material": {"mu": 1e6, "kappa": 1.0}, "supports": [{"node": 0, "fix": ["x", "y", "theta"]}],
           "loads": [{"node": 1, "force": [0.0, 0.0], "moment": t, "fibre": 0}]}
    sol, path = solve(doc)
    tip = sol.displacement[1]
    assert np.abs(tip - [np.sin(t) / t - 1, (1 - np.cos(t)) / t]).max() < 1e-3
    assert abs(sol.rotation[0, 1] - t) < 1e-9 and "WARNING" not in str(sol.notes)
    assert path["path_error"][-1] <= 2.5e-4 and int(np.max(path["segment_elements"])) <= 16


@pytest.mark.parametrize("angle", [0.0, 0.7, np.pi])
def test_straight_bar_in_tension_has_no_error_to_estimate(angle):
    """A straight four-segment bar pulled along its axis, at any angle, bends nowhere:
    its estimate is at rounding, nothing is refined and nothing warned.  (Before, its
    moments, zero but for rounding, were what the estimate's moment changes were divided
    by: 4.6e5 at 0.7 rad, 7.4e5 at pi, every segment refined to its cap.)"""
    n, c, s = 4, np.cos(angle), np.sin(angle)
    doc = {"femnet_problem": 1, "nodes": [[c * i / n, s * i / n] for i in range(n + 1)],
           "fibres": [{"nodes": list(range(n + 1))}], "material": {"mu": 1e6, "kappa": 1.0},
           "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": n, "fix": ["y"] if abs(s) < 1e-9 else ["x"]}],
           "loads": [{"node": n, "force": [30 * c, 30 * s]}]}
    sol, path = solve(doc)
    assert path["path_error"].max() < 1e-6 and "WARNING" not in str(sol.notes)
    assert "split into up to 1 elements" in str(sol.notes), sol.notes
    u = sol.displacement[-1]
    np.testing.assert_allclose(u @ [c, s], 30 / 1e6, rtol=1e-4)      # N L / mu along the bar (the roller turns it: 6e-5)


@pytest.mark.parametrize("segments", [1, 4])
def test_column_past_the_load_where_its_ends_meet_snaps_there(segments):
    """At 3 P_E the pinned elastica passes the load where its ends meet (E(m) = K(m) / 2,
    P = 2.18338 P_E), where a rigid turn of the loop about the coincident ends costs
    nothing and beyond which the crossed loop turns over: load control stops there,
    naming the unstable-symmetric bifurcation, within 1e-4 of the elastica's load
    (measured 5e-5: the bar's extension), with one segment and with four (before, the
    four-segment column stepped over it: located with a chord guess, Newton failed)."""
    m = brentq(lambda m: ellipe(m) / ellipk(m) - 0.5, 0.1, 0.99)
    ratio = (2 * ellipk(m) / np.pi) ** 2
    with pytest.raises(FloppyNetworkError, match="load falls on both sides") as info:
        solve(column(3.0, segments))
    assert abs(3.0 * info.value.load_factor / ratio - 1) < 1e-4


def test_primary_branch_kept_is_unstable_and_says_so(tmp_path, capsys):
    """``branch="primary"``: the column stays straight past its bifurcation, every point
    beyond counted unstable, the solution's status ``unstable``; the command line writes
    it and exits with status 3."""
    sol, path = solve(column(1.5), branch="primary")
    assert abs(sol.displacement[-1, 0] + 1.5 * PE / 1e6) < 1e-9              # straight: only P / mu
    assert path["path_negative"][-1] == 1 and path["path_negative"][0] == 0 and sol.status == "unstable"
    assert "LAST UNSTABLE" in str(sol.notes) and "primary branch kept" in str(sol.notes)
    (tmp_path / "c.json").write_text(json.dumps(column(1.5)))
    out = tmp_path / "sol.npz"
    assert main(["solve", str(tmp_path / "c.json"), "--nonlinear", "--branch", "primary", "-o", str(out)]) == 3
    assert "unstable" in capsys.readouterr().err
    with np.load(out, allow_pickle=False) as z:
        assert str(z["status"]) == "unstable"


@pytest.mark.parametrize("ratio", [1.1, 1.5])
def test_a_forced_single_element_names_the_element_count(ratio):
    """``segment_elements=1``: one cubic buckles only at 12 kappa / l^2 = 1.216 P_E (at
    1.1 P_E it stays straight) and its own post-buckling falls (at 1.5 P_E load control
    stops there); either way the answer or the refusal says the element count is the cause."""
    if ratio < 12 / np.pi ** 2:
        sol, _ = solve(column(ratio), segment_elements=1)
        assert abs(sol.displacement[-1, 0] + ratio * PE / 1e6) < 1e-9          # straight
        assert "the element count limits the answer" in str(sol.notes)
        return
    with pytest.raises(FloppyNetworkError, match="the element count limits the answer") as info:
        solve(column(ratio), segment_elements=1)
    assert abs(info.value.load_factor * ratio / (12 / np.pi ** 2) - 1) < 1e-3
