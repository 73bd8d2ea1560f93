"""Bulk moduli of periodic networks: known lattices, affine limit and bound,
isotropy, floppy networks, the CLI contract and the figure scripts."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from femnet.errors import FemnetError

from femnet.analysis.affine import isotropic_moduli, mu_aff
from femnet.bulk import (
    COLUMNS, bulk_ensemble, bulk_run, elastic_tensor, isotropic_C, moduli, strain_load, summarize)
from femnet.cli import main
from femnet.frame.dofs import make_dofs
from femnet.frame.energy import segment_energies
from femnet.network.model import Network
from femnet.network.periodic import make_periodic_network, periodic_lattice
from femnet.solvers import make_solver

ROOT = Path(__file__).resolve().parents[1]
TRI_BOX = (4.0, 2 * np.sqrt(3))


def test_moduli_of_isotropic_tensor():
    G, B = 0.7, 2.1
    m = moduli(isotropic_C(G, B))
    assert m["G"] == pytest.approx(G) and m["B"] == pytest.approx(B)
    assert m["Y"] == pytest.approx(4 * B * G / (B + G))
    assert m["nu"] == pytest.approx((B - G) / (B + G))
    assert m["Y_y"] == pytest.approx(m["Y"]) and m["nu_y"] == pytest.approx(m["nu"])
    assert np.allclose(isotropic_moduli(isotropic_C(G, B)), (G, B, m["Y"], m["nu"]))


@pytest.mark.parametrize("l_b", [1e-3, 0.3])
def test_triangular_lattice_is_exactly_affine(l_b):
    # three families of lines through every node: affine by symmetry, any bending
    net = periodic_lattice(4, TRI_BOX, (0, 60, 120), l_b=l_b)
    sol = elastic_tensor(net)
    rho = 3 / (np.sqrt(3) / 2)          # line density: 3 families, spacing sqrt3/2
    exact = rho / 8 * np.array([[3, 1, 0], [1, 3, 0], [0, 0, 1]])
    assert sol.status == "ok"
    assert np.allclose(sol.C, exact, atol=1e-10)
    assert np.allclose(sol.C_aff, exact, atol=1e-12)
    m = moduli(sol.C)
    assert m["G"] == pytest.approx(rho / 8) and m["Y"] == pytest.approx(rho / 3)
    assert m["nu"] == pytest.approx(1 / 3)       # central-force (Cauchy) value, not 1/2
    assert np.allclose(sol.sfrac, 1.0)


def test_square_lattice_known_tensor_and_floppy_shear():
    # filaments along x and y, spacing 1: C11 = C22 = mu/a, C12 = 0, and shear costs
    # nothing (filaments rotate rigidly at the hinges): reported floppy, not as a modulus
    net = periodic_lattice(4, (4.0, 4.0), (0, 90), l_b=0.05)
    sol = elastic_tensor(net)
    assert np.allclose(sol.C, np.diag([1.0, 1.0, 0.0]), atol=1e-10)
    assert sol.status == "floppy"


def test_hinged_rigid_triangle_zero_mode_is_regularized():
    base = periodic_lattice(4, TRI_BOX, (0, 60, 120), l_b=0.05)
    p = base.points[0] + 0.0
    new = np.array([p + [0.2, 0.1], p + [0.05, 0.3]])
    pts = np.vstack([base.points, new])
    n0 = base.n_nodes
    tri = [(0, n0), (n0, n0 + 1), (n0 + 1, 0)]    # a triangle hinged at node 0
    segs, ang = [], []
    for a, b in tri:
        v = pts[b] - pts[a]
        segs.append((a, b))
        ang.append(np.arctan2(v[1], v[0]))
    nf = len(base.filament_angle)
    net = Network(points=pts, segments=np.vstack([base.segments, segs]),
                  filament=np.concatenate([base.filament, nf + np.arange(3)]),
                  boundary=np.zeros(len(pts), bool),
                  filament_angle=np.concatenate([base.filament_angle, ang]),
                  l_b=0.05, kappa=0.05 ** 2, shift=np.vstack([base.shift, np.zeros((3, 2), int)]),
                  box=base.box)
    sol = elastic_tensor(net)
    assert sol.status == "regularized"
    assert np.allclose(sol.C, elastic_tensor(base).C, rtol=1e-8, atol=1e-10)


@pytest.fixture(scope="module")
def rnet():
    return make_periodic_network(15.0, 2.5, 5, lam=0.191, min_segment=1e-4)


def test_strain_load_energies_match_tensor(rnet):
    """The LoadCase path (frame.energy.segment_energies) gives the same energy."""
    from femnet.bulk.tensor import pin_one_per_cluster
    from femnet.frame.assembly import assemble

    sol = elastic_tensor(rnet)
    e = np.array([0.3, -0.2, 0.5])
    p = pin_one_per_cluster(rnet)
    dofs = make_dofs(p)
    load = strain_load(p, dofs, e)
    x, _ = make_solver(assemble(p, dofs)).solve(load.rhs)
    st, be, _ = segment_energies(p, dofs, x, load)
    assert (st.sum() + be.sum()) / sol.area == pytest.approx(0.5 * e @ sol.C @ e, rel=1e-8)
    assert np.allclose(sol.C, sol.C.T)


def test_affine_bound_and_stiff_bending_limit():
    # dense network: with very stiff bending only end effects (~l_c/L) remain
    net = make_periodic_network(29.1, 3.0, 1, lam=0.191, min_segment=1e-4)
    Gs = []
    for lam in (0.003, 0.05, 0.191, 0.5):
        l_c = 1 / 29.1
        sol = elastic_tensor(net.with_stiffness(l_c * (l_c / lam) ** 3))
        # the affine field is a trial field: C_aff - C is positive semi-definite
        assert np.linalg.eigvalsh(sol.C_aff - sol.C).min() > -1e-8 * sol.C_aff.max()
        Gs.append(sol.C[2, 2])
        if lam == 0.003:
            assert np.allclose(sol.C, sol.C_aff, rtol=0.02, atol=0.02 * sol.C_aff.max())
            assert sol.sfrac.min() > 0.99
    assert np.all(np.diff(Gs) < 0)     # softer filaments, softer network


def test_ensemble_isotropy_and_affine_closed_form():
    res = bulk_ensemble(15.0, 2.5, 6, 40, lam=0.191)
    good = [r for r in res if r.valid]
    assert len(good) >= 5
    C = np.array([r.C for r in good])
    Ca = np.array([r.C_aff for r in good])
    sem = C.std(axis=0, ddof=1) / np.sqrt(len(C))
    d = C[:, 0, 0] - C[:, 1, 1]
    assert abs(d.mean()) < 3 * d.std(ddof=1) / np.sqrt(len(d)) + 1e-12
    assert abs(C[:, 0, 2].mean()) < 3 * sem[0, 2] + 1e-12
    assert abs(C[:, 1, 2].mean()) < 3 * sem[1, 2] + 1e-12
    # exact affine tensor vs the closed form mu_aff(L, l_c) (isotropic part)
    G_aff = np.array([isotropic_moduli(c)[0] for c in Ca])
    assert G_aff.mean() == pytest.approx(mu_aff(1.0, 1 / 15.0), rel=0.06)
    s = summarize(res)
    assert s["n_valid"] == len(good)
    assert 0 < s["mean"]["G_rel"] < 1 and 0 < s["mean"]["sfrac_shear"] < 1


def test_floppy_below_threshold_reported():
    r = bulk_run(4.5, 2.5, 0, lam=0.2)
    assert r.status == "no-spanning-cluster" and not r.valid
    assert all(np.isnan(r.values[k]) for k in COLUMNS[1:])
    with pytest.raises(FemnetError, match="exceed 2 L"):          # bad input still raises
        bulk_run(20.0, 1.5, 0, lam=0.2)


def _cli(args, capsys):
    rc = main(args)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_contract(capsys, tmp_path):
    f = tmp_path / "bulk.csv"
    rc, out, _ = _cli(["bulk", "--L-over-lc", "15", "--lambda-over-L", "0.191", "--box", "2.5",
                       "-n", "2", "--seed", "1", "--csv", "-o", str(f)], capsys)
    assert rc == 0
    lines = out.strip().splitlines()
    assert lines[0].split(",") == list(COLUMNS)
    assert len(lines) == 4
    assert [ln.split(",")[0] for ln in lines[1:]] == ["1", "2", "mean"]
    rows = np.array([[float(x) for x in ln.split(",")[1:]] for ln in lines[1:]])
    assert np.allclose(rows[-1], rows[:2].mean(axis=0), rtol=1e-5)
    assert np.all(rows[:, 0] < rows[:, 4])            # G < G_aff
    text = f.read_text()
    assert "# L_over_lc = 15" in text and "# lam = 0.191" in text and ",status" in text
    rc, out2, _ = _cli(["bulk", "--L-over-lc", "15", "--l-b", "1e-3", "--box", "2.5", "-n", "1",
                        "--seed", "1", "--csv"], capsys)
    assert rc == 0 and out2.splitlines()[0] == lines[0]


def test_cli_floppy_and_bad_input(capsys):
    rc, out, err = _cli(["bulk", "--L-over-lc", "4.5", "--box", "2.5", "-n", "1", "--csv"], capsys)
    assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1   # no network has moduli
    assert "no-spanning-cluster: 1" in err and "no cluster wraps" in err
    for bad in (["--box", "1.5"], ["--box", "3", "3", "3"], ["-n", "0"], ["--L-over-lc", "2"],
                ["--lambda-over-L", "-1"]):
        rc, out, err = _cli(["bulk", *bad], capsys)
        assert rc == 2 and err.startswith("femnet: error:") and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("script,args,files", [
    ("05_bulk_moduli.py", ["--n", "1", "--lc", "10", "--lam", "0.2", "1", "--box", "2.5"],
     ["fig15_Y.png", "fig16_nu.png", "G_collapse.png", "sfrac_shear.png", "bulk_moduli.csv"]),
    ("06_rigidity_threshold.py", ["--n", "2", "--lc", "5", "8", "--box", "2.5"],
     ["threshold.png", "threshold.csv"]),
])
def test_example_scripts_tiny(tmp_path, script, args, files):
    r = subprocess.run([sys.executable, str(ROOT / "examples" / script), "-o", str(tmp_path), *args],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    for f in files:
        assert (tmp_path / f).stat().st_size > 0
