"""The energy minimisers of ``femnet bench minimisers`` reach femnet Newton's minimum."""

import numpy as np
import pytest

from femnet.bench.minimisers import Objective, cantilever, compare_step, fire, largest_stiffness


@pytest.fixture(scope="module")
def rows():
    fr = cantilever()
    return {r["method"]: r for r in compare_step(fr, np.zeros(fr.n_dof), 1.0, max_iter=20_000,
                                                   max_seconds=np.inf)}


def test_newton_reference_converged(rows):
    r = rows["newton"]
    assert r["converged"] and r["rel_residual"] <= 1e-8 and r["dPi"] == 0 and r["dx"] == 0


def test_fire_reaches_the_tolerance_and_the_newton_minimum(rows):
    r = rows["fire"]
    assert r["converged"] and r["rel_residual"] <= 1e-8, r
    assert r["gradient_evals"] == r["iterations"] + 1
    assert abs(r["dPi"]) < 1e-12 and r["dx"] < 1e-6, r


def test_lbfgs_reaches_the_newton_minimum(rows):
    # scipy's L-BFGS-B stops where its energy line search sees no decrease any more (the
    # potential's rounding): at this frame a relative residual of ~1e-7, reported, not hidden
    r = rows["lbfgs"]
    assert r["rel_residual"] < 1e-6 and abs(r["dPi"]) < 1e-12 and r["dx"] < 1e-6, r
    assert r["converged"] or "scipy" in r["note"]


def test_fire_is_a_descent_method_from_a_perturbed_minimum():
    fr = cantilever(n=4)
    rng = np.random.default_rng(0)
    x = rng.normal(scale=0.05, size=fr.n_dof)
    obj = Objective(fr, 1.0)
    E0, _ = obj(x)
    y, its, ok = fire(obj, x, 1e-8, 1.0 / np.sqrt(largest_stiffness(fr, x, 1.0)), max_iter=20_000)
    assert ok and its > 0 and obj.rel <= 1e-8
    assert fr.energy(y, 1.0)[0] < E0
