"""3D bulk elasticity (femnet.bulk) against closed forms.

Every check here can fail: the simple-cubic lattice (hinged, welded, spring
crosslinks) against its exact tensor, the square lattice through the same
code path in 2D, exact identities of the affine tensor, and random straight
rods (built here: exactly intersecting straight rods in a periodic box) for
the affine bound and the approach to the affine limit as kappa grows.
"""

from dataclasses import dataclass

import numpy as np
import pytest

from femnet.bulk.moduli import anisotropy, isotropic_projection, isotropic_tensor, moduli
from femnet.bulk.strain import (VOIGT_LABELS, imposed_displacements, strain_projection, strain_tensor,
                                unit_strains)
from femnet.bulk.tensor import affine_tensor, bulk_dofs, elastic_tensor
from femnet.errors import FemnetError
from femnet.frame.dofs import HINGED, SPRING, WELDED
from femnet.network.model import SegmentGeometry


@dataclass
class Frame(SegmentGeometry):
    """The least a periodic frame model carries (:mod:`femnet.frame.dofs`), 2D or 3D."""

    points: np.ndarray
    segments: np.ndarray
    filament: np.ndarray
    shift: np.ndarray
    box: np.ndarray
    joint: np.ndarray
    k_theta: np.ndarray
    mu: object = 1.0
    kappa: object = 1.0
    kappa_t: object = None

    @property
    def fix(self):
        return np.zeros((len(self.points), self.points.shape[1] + 1), bool)


def cubic_lattice(n, a=1.0, dim=3, joint=HINGED, k_theta=0.0, **kw):
    """Periodic simple-cubic (3D) / square (2D) lattice of ``n^dim`` sites, spacing ``a``:
    every line of bonds along x, y (, z) one straight closed fibre (a ring of ``n``
    segments through the periodic shift), every site a crosslink of ``dim`` fibres."""
    idx = np.stack(np.meshgrid(*[np.arange(n)] * dim, indexing="ij"), -1).reshape(-1, dim)
    flat = lambda c: np.ravel_multi_index(tuple((c % n).T), (n,) * dim)   # noqa: E731
    seg, shift, fil, pos = [], [], [], []
    for k in range(dim):
        pos.append(idx[:, k])
        e = np.eye(dim, dtype=int)[k]
        seg.append(np.column_stack([flat(idx), flat(idx + e)]))
        shift.append((idx + e) // n)
        other = np.delete(idx, k, axis=1)
        fil.append(k * n ** (dim - 1) + np.ravel_multi_index(tuple(other.T), (n,) * (dim - 1)))
    N = len(idx)
    seg, shift, fil = np.concatenate(seg), np.concatenate(shift), np.concatenate(fil)
    order = np.lexsort((np.concatenate(pos), fil))                      # along each fibre
    return Frame(idx * float(a), seg[order], fil[order], shift[order], np.full(dim, n * float(a)),
                 np.full(N, joint, np.int8), np.full(N, float(k_theta)), **kw)


def sc_shear(a, kappa, joint, k_theta=0.0):
    """Closed-form C44 = C55 = C66 of the simple-cubic lattice (docs/bulk.md, 3D section)."""
    if joint == HINGED:
        return 0.0
    if joint == WELDED:
        return 6 * kappa / a ** 4
    return 6 * kappa * k_theta / (a ** 3 * (a * k_theta + 4 * kappa))


def test_voigt_convention():
    rng = np.random.default_rng(0)
    for dim in (2, 3):
        t = rng.normal(size=(5, dim))
        t /= np.linalg.norm(t, axis=1)[:, None]
        e = rng.normal(size=len(VOIGT_LABELS[dim]))
        E = strain_tensor(e)
        assert np.allclose(E, E.T) and E.shape == (dim, dim)
        np.testing.assert_allclose(np.einsum("mi,ij,mj->m", t, E, t), strain_projection(t) @ e)
        # engineering shear: the energy 1/2 e.C.e of an isotropic solid is lam/2 tr^2 + G eps:eps
        C = isotropic_tensor(0.7, 1.9, dim)
        lam = 1.9 - 2 * 0.7 / dim
        assert np.isclose(0.5 * e @ C @ e, 0.5 * lam * np.trace(E) ** 2 + 0.7 * np.sum(E * E))
    assert VOIGT_LABELS[3] == ("xx", "yy", "zz", "yz", "xz", "xy")
    with pytest.raises(FemnetError, match="3 \\(2D\\) or 6 \\(3D\\)"):
        strain_tensor([1, 2, 3, 4])


def test_imposed_displacements_3d_layout():
    net = cubic_lattice(3, a=0.5)
    d0 = imposed_displacements(net)
    assert d0.shape == (6, net.n_segments, 12)
    v = net.segment_vectors()
    np.testing.assert_allclose(d0[:, :, 6:9], np.einsum("kij,mj->kmi", unit_strains(3), v))
    assert not d0[:, :, :6].any() and not d0[:, :, 9:].any()


def test_isotropic_projection_and_moduli():
    C = isotropic_tensor(2.0, 5.0, 3)
    m = moduli(C)
    assert np.isclose(m["G"], 2) and np.isclose(m["K"], 5) and m["aniso"] < 1e-15
    assert np.isclose(m["E"], 9 * 5 * 2 / 17) and np.isclose(m["nu"], 11 / 34)
    assert np.isclose(m["Y_x"], m["E"]) and np.isclose(m["nu_xy"], m["nu"])
    # projection is linear and idempotent; an added cubic part does not move it
    cub = np.diag([1.0, 1, 1, -0.5, -0.5, -0.5]) + np.pad(-0.5 * (np.ones((3, 3)) - np.eye(3)), (0, 3))
    assert np.allclose(isotropic_projection(cub), 0, atol=1e-15)
    assert np.allclose(isotropic_projection(C + cub), (2, 5))
    assert anisotropy(C + cub) > 0.1
    # 2D: the projection is the isotropic average of femnet.analysis.affine
    from femnet.analysis.affine import isotropic_moduli
    C2 = np.array([[3.0, 1.2, 0.1], [1.2, 2.5, -0.2], [0.1, -0.2, 0.9]])
    G, B, _, _ = isotropic_moduli(C2)
    assert np.allclose(isotropic_projection(C2), (G, B))


@pytest.mark.parametrize("joint,k_theta", [(HINGED, 0.0), (WELDED, 0.0), (SPRING, 0.03), (SPRING, 3.0)])
def test_simple_cubic_closed_form(joint, k_theta):
    n, a, mu, kappa = 4, 0.7, 1.3, 0.02
    net = cubic_lattice(n, a, joint=joint, k_theta=k_theta, mu=mu, kappa=kappa, kappa_t=0.011)
    sol = elastic_tensor(net)
    ref = np.zeros((6, 6))
    ref[range(3), range(3)] = mu / a ** 2
    ref[range(3, 6), range(3, 6)] = sc_shear(a, kappa, joint, k_theta)
    np.testing.assert_allclose(sol.C, ref, rtol=0, atol=1e-10 * mu / a ** 2)
    assert sol.C.shape == (6, 6) and sol.dim == 3 and sol.area == pytest.approx((n * a) ** 3)
    # the affine (stretching) tensor: only the normal block, and C below it unless joints carry moments
    np.testing.assert_allclose(sol.C_aff, np.diag([mu / a ** 2] * 3 + [0] * 3), atol=1e-14)
    assert np.all(sol.stretch[:3] / sol.total[:3] > 1 - 1e-10)        # axial strain: pure stretching
    assert np.all(sol.twist < 1e-12 * sol.total.max())                  # no line twists
    if joint == HINGED:
        assert sol.status == "floppy" and sol.bound == "affine"
        assert sol.n_spins == 3 * n * n                                # every line spins
    else:
        assert sol.status == "ok" and sol.bound == "relaxed" and sol.n_spins == 0
        assert np.all(sol.sfrac[3:] < 1e-10)                           # shear: pure bending
        # the welded lattice is affine at the nodes: the relaxed bound is attained
        if joint == WELDED:
            np.testing.assert_allclose(sol.C_relaxed, sol.C, atol=1e-10 * mu / a ** 2)


def test_square_lattice_2d_same_path():
    """The same code path in 2D: the welded square lattice, C66 = 6 kappa / a^3."""
    n, a, mu, kappa = 5, 0.6, 1.0, 0.01
    sol = elastic_tensor(cubic_lattice(n, a, dim=2, joint=WELDED, mu=mu, kappa=kappa))
    ref = np.diag([mu / a, mu / a, 6 * kappa / a ** 3])
    np.testing.assert_allclose(sol.C, ref, atol=1e-10)
    assert sol.dim == 2 and sol.n_spins == 0 and np.all(sol.twist == 0)
    spring = elastic_tensor(cubic_lattice(n, a, dim=2, joint=SPRING, k_theta=0.1, mu=mu, kappa=kappa))
    assert np.isclose(spring.C[2, 2], 6 * kappa * 0.1 / (a ** 2 * (a * 0.1 + 6 * kappa)), rtol=1e-10)


def test_bulk_dofs_remove_spins_and_pin_clusters():
    net = cubic_lattice(3)
    dofs, n_spins = bulk_dofs(net)
    assert n_spins == 27
    # 27 nodes x 3 translations - 3 pinned + 81 incidences x 3 rotations - 27 spins
    assert dofs.n_dof == 27 * 3 - 3 + 81 * 3 - 27
    with pytest.raises(FemnetError, match="periodic network"):
        elastic_tensor(Frame(net.points, net.segments, net.filament, None, None, net.joint,
                             net.k_theta))


# -- random rods -------------------------------------------------------------------------

def test_affine_tensor_isotropic_projection_is_exact():
    """One segment: C_iijj = C_ijij = mu l / V, so G = rho mu / 15, K = rho mu / 9 exactly,
    whatever the orientations (here: random segments, far from isotropic)."""
    rng = np.random.default_rng(2)
    m = 40
    pts = rng.uniform(0, 2, (2 * m, 3))
    v = rng.normal(size=(m, 3)) * [1, 0.3, 0.1]
    pts[m:] = pts[:m] + v
    net = Frame(pts, np.column_stack([np.arange(m), m + np.arange(m)]), np.arange(m),
                np.zeros((m, 3), int), np.full(3, 2.0), np.zeros(2 * m, np.int8), np.zeros(2 * m),
                mu=1.7)
    C = affine_tensor(net)
    rho = np.linalg.norm(v, axis=1).sum() / 8.0
    G, K = isotropic_projection(C)
    assert np.isclose(G, 1.7 * rho / 15, rtol=1e-12) and np.isclose(K, 1.7 * rho / 9, rtol=1e-12)
    assert np.isclose(moduli(C)["nu"], 0.25, rtol=1e-12) and moduli(C)["aniso"] > 0.3


def test_random_rods_bound_and_affine_limit():
    """Random rods (femnet.network.rods3d): C below the affine bound for every
    kappa, growing with kappa in the matrix sense, approaching C_aff in the
    stiff limit and bending-dominated when soft (measured values in docs/bulk.md)."""
    rods3d = pytest.importorskip("femnet.network.rods3d")
    net = rods3d.make_rod_network(8.0, 2.2, 1, lam=0.1, capture=0.03)
    l_c = 1 / 8.0
    out = []
    for lam in (0.4, 0.1, 0.02):
        sol = elastic_tensor(net.with_stiffness(l_c * (l_c / lam) ** 3))
        assert sol.status in ("ok", "regularized") and sol.dim == 3
        # straight rods, ball joints, the strain taken at the tied ends: C_aff is exact for
        # an admissible field, so the bound holds against C_aff itself
        assert sol.bound == "affine" and sol.n_spins > 0.9 * (net.filament.max() + 1)
        assert np.linalg.eigvalsh(sol.C_aff - sol.C).min() > -1e-7 * sol.C_aff.max()
        assert abs(moduli(sol.C)["nu"] - 0.25) < 0.02                   # Cauchy value, every lambda
        out.append((sol, moduli(sol.C)["G"] / moduli(sol.C_aff)["G"]))
    for (s1, _), (s2, _) in zip(out, out[1:]):
        assert np.linalg.eigvalsh(s2.C - s1.C).min() > -1e-9 * s2.C.max()
    g = [x[1] for x in out]
    sf = [x[0].sfrac_shear for x in out]
    assert g[0] < g[1] < g[2] and sf[0] < sf[1] < sf[2]
    assert g[2] > 0.9 and sf[2] > 0.99 and g[0] < 0.05 and sf[0] < 0.3


# -- femnet bulk --dim 3 -------------------------------------------------------------------

@pytest.mark.parametrize("argv,words", [
    (["--dim", "3", "--box", "3", "3"], ["--box", "three"]),
    (["--capture", "0.1"], ["--capture", "--dim 3"]),
    (["--dim", "3", "--capture", "2"], ["--capture", "(0, 1)"]),
])
def test_cli_bulk_dim3_refusals(argv, words, capsys):
    from femnet.cli import main
    assert main(["bulk", "-n", "1"] + argv) == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words), err


def test_cli_bulk_dim3(capsys, tmp_path):
    pytest.importorskip("femnet.network.rods3d")
    from femnet.cli import main
    out = tmp_path / "b3.csv"
    assert main(["bulk", "--dim", "3", "--L-over-lc", "6", "--box", "2.2", "--capture", "0.05",
                 "--lambda-over-L", "0.1", "-n", "1", "--seed", "1", "--csv", "-o", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "seed,G,K,E,nu,G_aff,K_aff,nu_aff,sfrac_shear,aniso"
    row = dict(zip(lines[0].split(","), map(float, lines[1].split(","))))
    assert 0 < row["G"] < row["G_aff"] and row["nu_aff"] == pytest.approx(0.25)
    assert "# dim = 3" in out.read_text()


@pytest.mark.slow
def test_example_13_runs_small(tmp_path):
    """examples/13_3d_networks.py --small: the lattice table matches its closed form and
    both figures are written."""
    import subprocess
    import sys
    from pathlib import Path
    script = Path(__file__).resolve().parents[1] / "examples" / "13_3d_networks.py"
    r = subprocess.run([sys.executable, str(script), "-o", str(tmp_path), "--small"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    err = float(r.stdout.split("largest difference: ")[1].split()[0])
    assert err < 1e-10
    for name in ("fig3d_rods_lambda.png", "fig3d_continuum_greens.png"):
        assert (tmp_path / name).stat().st_size > 1000
