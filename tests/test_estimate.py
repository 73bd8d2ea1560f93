"""The error estimate (femnet.nonlinear.estimate), the spans of the compression rule
(femnet.nonlinear.refine) and the spectrum of the stability tracking
(femnet.nonlinear.stability), each against an exact or independent answer."""

import numpy as np
import pytest

from femnet.io.problemfile import problem_from_dict
from femnet.nonlinear.corotational import Frame
from femnet.nonlinear.estimate import _chain_solve, estimate, relax_interior, tangent_solver
from femnet.nonlinear.newton import NewtonOptions
from femnet.nonlinear.path import solve_path
from femnet.nonlinear.refine import spans
from femnet.nonlinear.segments import map_state, subdivide
from femnet.nonlinear.stability import classify, spectrum
from femnet.problem.linear import imposed_end_displacements, prepare

from test_nonlinear_benchmarks import cantilever


def frame_of(doc):
    prob = problem_from_dict(doc)
    model, load, _, _ = prepare(prob)
    return Frame.from_model(model, d0=imposed_end_displacements(prob), f=load.nodal), prob, model


def solved(doc, K, steps=20):
    fr, prob, model = frame_of(doc)
    sub = subdivide(fr, [K] * len(fr.l0))
    res = solve_path(sub.frame, np.arange(1, steps + 1) / steps, NewtonOptions())
    return fr, sub, res


def test_chain_solve_is_the_block_tridiagonal_solve():
    rng = np.random.default_rng(0)
    n, k = 4, 9
    D = rng.standard_normal((n, k, 3, 3))
    D = D @ np.swapaxes(D, 2, 3) + 6 * np.eye(3)
    U = rng.standard_normal((n, k - 1, 3, 3))
    b = rng.standard_normal((n, k, 3))
    x = _chain_solve(D, U, b)
    for i in range(n):
        A = np.zeros((3 * k, 3 * k))
        for j in range(k):
            A[3 * j:3 * j + 3, 3 * j:3 * j + 3] = D[i, j]
        for j in range(k - 1):
            A[3 * j:3 * j + 3, 3 * j + 3:3 * j + 6] = U[i, j]
            A[3 * j + 3:3 * j + 6, 3 * j:3 * j + 3] = U[i, j].T
        np.testing.assert_allclose(x[i].ravel(), np.linalg.solve(A, b[i].ravel()), atol=1e-12)


def test_relaxed_interior_is_the_equilibrium_of_the_finer_model():
    """A cantilever solved with 4 elements, carried onto 8 (new nodes on the cubics) and
    relaxed with its tip held: the interior is in equilibrium (residual at its rounding),
    and relaxing the 8-element solution itself changes nothing."""
    fr, sub, res = solved(cantilever(10.0), 4)
    ref = subdivide(fr, [8])
    y = relax_interior(ref, map_state(sub, ref, res.x, 1.0), 1.0)
    R, st = ref.frame.residual(y, 1.0)
    scale = np.abs(ref.frame.element_forces(st)).max()
    assert np.abs(R[ref.n_dof0:]).max() < 1e-8 * scale
    assert np.abs(y[:ref.n_dof0] - res.x[:sub.n_dof0]).max() == 0          # the original dofs held
    _, sub8, res8 = solved(cantilever(10.0), 8)
    z = relax_interior(sub8, res8.x, 1.0)
    assert np.abs(z - res8.x).max() < 1e-9


def test_estimate_vanishes_where_the_cubic_is_exact():
    """A small end load: the cubic is the exact Euler-Bernoulli solution of an end-loaded
    beam, so the finer model releases nothing and moves nothing."""
    fr, sub, res = solved(cantilever(1e-6), 2, steps=1)
    est = estimate(fr, sub, res.x, 1.0, res.state)
    assert est.value < 1e-6 and abs(est.eta).max() < 1e-12 * abs(res.path["path_energy"][-1]) + 1e-30


def test_estimate_falls_at_the_rate_of_the_cubic_and_tracks_the_error():
    """Large rotations (PL^2/EI = 3): the estimate falls as the cubic's h^4 once the
    elements resolve the rotation (2^2.8 from 2 to 4 elements, 2^4 beyond) and stays
    within a factor 4 of the true change under refinement (docs/nonlinear.md: 0.4-3.8)."""
    est, tip = [], []
    for K in (2, 4, 8, 16):
        fr, sub, res = solved(cantilever(3.0), K)
        est.append(estimate(fr, sub, res.x, 1.0, res.state).value)
        tip.append(res.x[:3])
    rates = np.log2(np.array(est[:-1]) / np.array(est[1:]))
    assert rates[0] > 2.5 and np.all(rates[1:] > 3.7), rates
    for K in range(3):
        change = np.abs(tip[K + 1] - tip[K]).max() / np.abs(tip[-1]).max()
        assert 0.25 < est[K] / change < 4, (est[K], change)


def test_estimate_of_the_stress_alone_follows_the_envelope_theorem():
    """With the path rates, ``rate_change`` is the first-order change of ``dPi/dlam``: on
    a cantilever whose tip is pushed by an imposed displacement, against the reaction
    (the stress of this 'box') of the model refined and solved again."""
    doc = cantilever(0.0)
    doc["loads"] = []
    doc["supports"].append({"node": 1, "displacement": [0.0, -0.8]})
    fr, sub, res = solved(doc, 2)
    st = res.state
    b, _ = sub.frame.imposed_coupling(sub.frame.tangent(st))
    solve = tangent_solver(sub.frame, st)
    D = sub.frame.d0 - sub.frame.gather(solve(b))
    rates = np.concatenate([D[sub.first, :3], D[sub.last, 3:]], axis=1)
    est = estimate(fr, sub, res.x, 1.0, st, solve=solve, rates=rates)

    def dpi(sub_, x, st_):                          # dPi/dlam = sum_e f_e . d0_e
        return float(np.einsum("ei,ei->", sub_.frame.element_forces(st_), sub_.frame.d0))
    S = dpi(sub, res.x, st)
    _, sub4, res4 = solved(doc, 4)
    change = dpi(sub4, res4.x, res4.state) - S
    assert np.sign(est.rate_change) == np.sign(change) and 0.5 < est.rate_change / change < 2
    assert np.isnan(est.u) and est.value == est.energy


def test_spans_join_segments_at_plain_fibre_nodes_only():
    """A fibre of three segments is one span; a crosslink with another fibre, a support
    or a load at its inner nodes splits it."""
    nodes = [[0, 0], [1, 0], [2, 0], [3, 0], [1, -1], [1, 1]]
    held = [{"node": 0, "fix": ["x", "y"]}, {"node": 3, "fix": ["y"]}, {"node": 4, "fix": ["x", "y"]},
            {"node": 5, "fix": ["x", "y"]}]

    def labels(fibres=([0, 1, 2, 3], [4, 5]), supports=(), loads=()):
        doc = {"femnet_problem": 1, "nodes": nodes, "fibres": [{"nodes": list(f)} for f in fibres],
               "material": {"mu": 1.0, "kappa": 1e-3}, "supports": held + list(supports),
               "loads": list(loads)}
        fr, prob, model = frame_of(doc)
        return spans(fr, prob.segments, model.dofs.trans)
    lab = labels()
    assert lab[0] == lab[1] == lab[2] != lab[3]
    crossed = labels(fibres=([0, 1, 2, 3], [4, 1, 5]))
    assert crossed[0] != crossed[1] == crossed[2]
    loaded = labels(loads=[{"node": 2, "force": [0.0, 1.0]}])
    assert loaded[0] == loaded[1] != loaded[2]
    supported = labels(supports=[{"node": 1, "fix": ["y"]}])
    assert supported[0] != supported[1] == supported[2]


@pytest.mark.parametrize("ratio, negative", [(0.9, 0), (1.1, 1)])
def test_spectrum_counts_the_negative_eigenvalues_of_a_compressed_column(ratio, negative):
    """A straight pinned column of 8 elements, shortened as under ``ratio`` of its Euler
    load: stable below, one negative eigenvalue above (dense and sparse paths agree); the
    mode is a bifurcation (orthogonal to the load)."""
    from femnet.nonlinear import stability
    doc = {"femnet_problem": 1, "nodes": [[0, 0], [1, 0]], "fibres": [{"nodes": [0, 1]}],
           "material": {"mu": 1e6, "kappa": 1.0},
           "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": 1, "fix": ["y"]}],
           "loads": [{"node": 1, "force": [-ratio * np.pi ** 2 * (1 + 2.5e-4), 0.0]}]}
    fr, prob, model = frame_of(doc)
    sub = subdivide(fr, [8])
    x = np.zeros(sub.frame.n_dof)
    P = ratio * np.pi ** 2 * (1 + 2.5e-4)
    s = np.linspace(0, 1, 9)
    # the uniformly shortened straight state: u_x = -P/mu s at every node
    ux = np.concatenate([[0.0], -P / 1e6 * s[1:]])
    for e in range(8):
        for end, col in ((0, 0), (1, 3)):
            dof = sub.frame.edofs[e, col]
            if dof >= 0:
                x[dof] = ux[e + end]
    st = sub.frame.state(x, 1.0)
    dense = spectrum(sub.frame, st)
    old = stability.DENSE
    try:
        stability.DENSE = 0
        sparse = spectrum(sub.frame, st)
    finally:
        stability.DENSE = old
    assert dense.negative == sparse.negative == negative
    # (the sparse path's shift-invert factor is of S + ZERO I: eigenvalues within ~ZERO)
    assert abs(dense.lowest - sparse.lowest) < 1e-8 * abs(dense.lowest) + 2 * stability.ZERO
    if negative:
        assert classify(dense, sub.frame.load_rate(st)) == "bifurcation"
