"""femnet's problem engine against an independent dense KKT frame solver."""

import numpy as np
import pytest

from femnet.problem import solve
from femnet.problem.fibres import problem_from_fibres
from tests.independent_frame import solve_dense


def sticks(n, W, rng, lengths=(0.6, 1.4)):
    c, a = rng.random((n, 2)) * W, rng.random(n) * np.pi
    ln = rng.uniform(*lengths, n)
    t = np.column_stack([np.cos(a), np.sin(a)]) * ln[:, None]
    return [np.array([ci - 0.5 * ti, ci + 0.5 * ti]) for ci, ti in zip(c, t)]


def mixed(p, rng):
    """Random crosslink kinds, polydisperse moduli."""
    p.joint[:] = rng.integers(0, 3, p.n_nodes)
    p.k_theta[:] = 10.0 ** rng.uniform(-4, 0, p.n_nodes)
    p.fibre_mu = 10.0 ** rng.uniform(-0.5, 0.5, p.n_fibres)
    p.fibre_kappa = 10.0 ** rng.uniform(-4, -2, p.n_fibres)
    return p


def compare(p):
    s = solve(p)
    u, N, R = solve_dense(p)
    scale = np.abs(u).max()
    assert np.abs(s.displacement - u).max() <= 1e-6 * scale
    assert np.abs(s.axial_force - N).max() <= 1e-6 * np.abs(N).max()
    np.testing.assert_allclose(s.reaction, R, atol=1e-6 * max(np.abs(R).max(), 1e-300))
    return s


@pytest.mark.parametrize("seed", [0, 1])
def test_clamped_mixed_network_with_prescribed_displacements(seed):
    rng = np.random.default_rng(seed)
    p = mixed(problem_from_fibres(sticks(70, 2.5, rng), kappa=1e-3), rng)
    x = p.points[:, 0]
    left, right = x < np.quantile(x, 0.08), x > np.quantile(x, 0.92)
    p.fix[left] = True                                  # clamped edge
    p.fix[right, :2] = True
    p.prescribed[right] = [0.01, -0.005]                # displaced edge
    inner = np.nonzero(~(left | right))[0]
    p.force[rng.choice(inner, 3)] = rng.normal(size=(3, 2)) * 1e-3
    s = compare(p)
    tot = s.reaction.sum(0) + s.applied_force.sum(0)
    assert np.abs(tot).max() < 1e-7 * np.abs(s.reaction).max()


@pytest.mark.parametrize("seed", [2, 3])
def test_random_periodic_network_under_strain_and_force(seed):
    rng = np.random.default_rng(seed)
    p = mixed(problem_from_fibres(sticks(110, 3.0, rng, (0.8, 1.2)), box=[3.0, 3.0], kappa=1e-3), rng)
    p.strain = np.array([[0.004, 0.01], [0.0, -0.002]])   # a displacement gradient with rotation
    p.force[rng.choice(p.n_nodes, 2)] = rng.normal(size=(2, 2)) * 1e-3
    compare(p)


def test_periodic_lattice_under_strain_and_force():
    from tests.test_problem import triangular_lattice
    p, _ = triangular_lattice(6)
    p.joint[::3] = 1
    p.strain = np.array([[0.0, 0.02], [0.02, 0.0]])
    p.force[5] = [0.01, 0.0]
    compare(p)
