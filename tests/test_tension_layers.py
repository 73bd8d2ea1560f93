"""The tension refinement of ``femnet shear``'s ``auto`` (femnet.nonlinear.segments).

A taut segment bends in boundary layers ``sqrt(kappa / N)`` long at its ends;
:class:`TensionLayers` estimates what equal cubic elements overstate of that
energy, from the exact stability functions of a tie.  Checked here: the
closed form against a fine chain and its series, the chain's h^4 rate, the
estimate against the corotational frame's own energy, the refinement against
a finer discretisation on a stiffening network, and old shear files resuming
with the rule they were made with.
"""

import json

import h5py
import numpy as np
import pytest

from femnet.cli import main
from femnet.errors import FemnetError
from femnet.nonlinear.corotational import Frame
from femnet.nonlinear.newton import NewtonOptions
from femnet.nonlinear.path import solve_path
from femnet.nonlinear.segments import (TENSION_TOL, TensionLayers, chain_rotation_stiffness, subdivide,
                                       tension_rotation_stiffness)
from femnet.nonlinear.shear import shear_run, strain_steps
from femnet.nonlinear.shear_store import ShearStore


def test_tie_stiffness_matches_a_fine_chain_and_its_series_at_the_switch():
    s = np.array([0.0, 0.2, 0.4999, 0.5001, 2.0, 10.0, 60.0])
    exact = tension_rotation_stiffness(s)
    np.testing.assert_allclose(exact[0], [4.0, 2.0], rtol=0, atol=1e-15)
    # a fine chain converges to it (h^4): 96 elements, to 3e-7 up to s = 10 and 3e-4 at
    # s = 60 (elements 0.6 of the layer there)
    fine = chain_rotation_stiffness(np.full(len(s), 96), s)
    np.testing.assert_allclose(fine[:-1], exact[:-1], rtol=3e-7)
    np.testing.assert_allclose(fine[-1], exact[-1], rtol=3e-4)
    # series and closed form meet at the switch s = 0.5: across it a changes by its slope
    slope = 4 * 0.5 / 15 - 44 * 0.5 ** 3 / 6300 + 6 * 0.5 ** 5 / 27000
    assert abs(exact[3, 0] - exact[2, 0] - slope * 2e-4) < 1e-8        # the series to ~1e-9
    # a huge tension does not overflow: a -> s - 1, b -> 1 (the tie's end layers)
    big = tension_rotation_stiffness(np.array([1e4]))[0]
    np.testing.assert_allclose(big, [1e4 - 1, 1.0], rtol=1e-3)


def test_one_element_is_the_cubic_with_its_geometric_stiffness():
    s = np.array([0.0, 1.0, 7.0])
    one = chain_rotation_stiffness(np.ones(3, np.int64), s)
    np.testing.assert_allclose(one[:, 0], 4 + 2 * s ** 2 / 15, rtol=1e-14)
    np.testing.assert_allclose(one[:, 1], 2 - s ** 2 / 30, rtol=1e-14)


def test_chain_excess_falls_as_h4_once_the_layer_is_resolved():
    s = np.array([8.0])
    exact = tension_rotation_stiffness(s)[0, 0]
    ex = [chain_rotation_stiffness(np.array([K]), s)[0, 0] - exact for K in (8, 16, 32)]
    assert all(e > 0 for e in ex)                     # equal cubics are stiffer: an upper bound
    rates = np.log2(np.array(ex[:-1]) / np.array(ex[1:]))
    assert np.all(np.abs(rates - 4) < 0.3), rates


def taut_segment(theta_a, theta_b, strain, mu=1.0, kappa=1e-4):
    """One unit segment along x, every end dof imposed: stretched by ``strain``, its
    ends turned by ``theta_a``, ``theta_b`` (load factor 1)."""
    d0 = [[0.0, 0.0, theta_a, strain, 0.0, theta_b]]
    return Frame([[1.0, 0.0]], [[-1] * 6], mu, kappa, 0, d0=d0)


@pytest.mark.parametrize("K", [3, 6])
def test_estimate_is_the_frames_own_energy_excess_on_a_taut_segment(K):
    """The corotational frame's energy with K elements less its energy with 128,
    for end rotations small against the chord and a small axial strain, is what
    the estimate says (s = l sqrt(N / kappa) ~ 15.6: layers a sixteenth of the
    segment).  (At the same N with the axial strain 2.25e-2, mu = 1, the frame's
    excess is 0.79 of the estimate: the linear theory errs by ~10 times the axial
    strain, on the side of refining.)"""
    frame = taut_segment(0.01, -0.004, 2.25e-5, mu=1e3)
    W, est = {}, None
    for k in (K, 128):
        sub = subdivide(frame, [k])
        res = solve_path(sub.frame, [1.0], NewtonOptions())
        W[k] = sub.frame.energy(res.x, 1.0, res.state)[0]
        if k == K:
            layers = TensionLayers(sub, res.state)
            est = layers.excess(sub.counts)[0]
            assert 15 < layers.s[0] < 16.5
    assert est > 0
    assert abs(est / (W[K] - W[128]) - 1) < 0.03, (est, W[K] - W[128])


def test_compressed_and_bendless_segments_have_no_estimate():
    frame = Frame([[1.0, 0.0], [0.0, 1.0]], [[-1] * 6, [-1] * 6], 1.0, [1e-4, 0.0], 0,
                  d0=[[0, 0, 0.01, -1e-5, 0, 0.0], [0, 0, 0.01, 0, 1e-3, 0.0]])
    sub = subdivide(frame, [2, 1])
    st = sub.frame.state(np.zeros(sub.frame.n_dof), 1.0)
    np.testing.assert_array_equal(TensionLayers(sub, st).excess(sub.counts), [0.0, 0.0])


@pytest.mark.slow
def test_auto_refines_the_taut_segments_of_a_stiffening_network():
    """L/l_c = 12, lambda/L = 0.412, box 2.1 to gamma = 0.1: without the refinement (nor
    the error estimate, which sees the same layers) ``auto`` is over 1 % stiff against 12
    elements on every segment; with it, or with the estimate alone, within 0.5 %, with
    more elements than without and far fewer than 12 everywhere."""
    from femnet.bench.nonlinear import curve_errors
    strains = strain_steps(0.1, 6, "log", 1e-3)
    runs = {name: shear_run(12.0, (2.1, 2.1), 1, strains, lam=0.412, **kw)
            for name, kw in (("auto", {}), ("off", dict(tension_tol=0, error_tol=0)),
                             ("estimate", dict(tension_tol=0)), ("12", dict(segment_elements=12)))}
    assert all(r.valid for r in runs.values())
    err = {k: max(curve_errors(runs[k].values, runs["12"].values, strains).values())
           for k in ("auto", "off", "estimate")}
    assert err["off"] > 0.01 and err["auto"] < 0.005 and err["estimate"] < 0.005, err
    assert runs["off"].n_elements < runs["auto"].n_elements < 0.5 * runs["12"].n_elements
    # a fixed count is fixed: the tolerance does not touch it
    fixed = shear_run(12.0, (2.1, 2.1), 1, strains[:3], lam=0.412, segment_elements=6, tension_tol=1e-9)
    same = shear_run(12.0, (2.1, 2.1), 1, strains[:3], lam=0.412, segment_elements=6)
    np.testing.assert_array_equal(fixed.values["stress"], same.values["stress"])


@pytest.mark.parametrize("bad", [-1e-3, float("nan"), float("inf")])
def test_bad_tension_tol_is_a_femnet_error(bad):
    with pytest.raises(FemnetError, match="tension_tol"):
        shear_run(8.0, (2.1, 2.1), 1, [0.0, 1e-3], lam=0.191, tension_tol=bad)


def test_a_file_from_before_the_refinement_resumes_with_its_rule(tmp_path):
    """A shear file whose keywords lack ``tension_tol`` (written before the
    refinement) reads as ``tension_tol = 0`` and resumes with it: its next network is
    the old rule's, bit for bit; a new file records the current tolerance."""
    net = ["--L-over-lc", "12", "--box", "2.1", "--lambda-over-L", "0.412", "--strain-max", "0.1",
           "--steps", "3", "--spacing", "log", "--log-from", "0.001", "--seed", "1"]
    path = str(tmp_path / "old.h5")
    assert main(["shear", *net, "-n", "1", "-o", path, "-q"]) == 0
    with h5py.File(path, "r+") as f:                  # make it an old file: no tension_tol
        kw = json.loads(f.attrs["keywords"])
        assert kw.pop("tension_tol") == TENSION_TOL
        f.attrs["keywords"] = json.dumps(kw)
        p = json.loads(f.attrs["parameters"])
        p.pop("tension_tol", None)
        f.attrs["parameters"] = json.dumps(p)
        del f.attrs["checksum"]                         # nor the checksum, newer still
    assert ShearStore.load(path).params["keywords"]["tension_tol"] == 0.0
    assert main(["shear", *net, "-n", "2", "-o", path, "-q"]) == 0
    strains = strain_steps(0.1, 3, "log", 1e-3)
    old = shear_run(12.0, (2.1, 2.1), 2, strains, lam=0.412, tension_tol=0)
    new = shear_run(12.0, (2.1, 2.1), 2, strains, lam=0.412)
    with h5py.File(path, "r") as f:
        got = f["network_stress"][1]
        assert json.loads(f.attrs["keywords"])["tension_tol"] == 0.0
    np.testing.assert_array_equal(got, old.values["stress"])
    assert not np.array_equal(old.values["stress"], new.values["stress"])   # the rules differ here


@pytest.mark.parametrize("euler_loads", [10, 30, 100])
def test_solve_auto_gives_a_taut_segments_end_moment_of_the_exact_tie(euler_loads):
    """``solve_nonlinear``'s ``auto`` refines a taut segment until the moment at its
    turned end is the tie's, ``(kappa / l) a(s) theta``, within 0.3 %; four elements
    (``auto`` before the refinement) are 1.9 %, 8.6 % and 33 % off at 10, 30 and 100
    Euler loads.  Every dof is imposed (a state without free original dofs)."""
    from femnet.nonlinear.solve import solve_nonlinear
    kappa, mu, theta = 1e-3, 1e3, 1e-3
    eps = euler_loads * np.pi ** 2 * kappa / mu
    frame = Frame([[1.0, 0.0]], [[-1] * 6], mu, kappa, 0, d0=[[0.0, 0.0, theta, eps, 0.0, 0.0]])
    err = {}
    for K in (4, "auto"):
        out = solve_nonlinear(frame, [[0, 1]], [[-1, -1], [-1, -1]], steps=1, segment_elements=K)
        s = np.sqrt(out["axial_force"][0] / kappa)
        a = tension_rotation_stiffness(np.array([s]))[0, 0]
        err[K] = out["moment"][0, 0] / (kappa * a * theta) - 1
    assert 0 <= err["auto"] < 3e-3 and err[4] > 0.015, err
