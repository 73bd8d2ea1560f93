"""The 3D point-force response (femnet greens --dim 3): solves, binning, files."""

import os
from dataclasses import replace

import numpy as np
import pytest

from femnet.bulk.backbone import rigid_backbone
from femnet.bulk.moduli import moduli
from femnet.bulk.tensor import elastic_tensor
from femnet.continuum.greens3d import fourier_greens3d_tensor, periodic_greens3d
from femnet.ensemble.grid3d import SHELL_FIELDS, Grid3D
from femnet.ensemble.store import Store
from femnet.errors import FemnetError
from femnet.greens.binning3d import bin_sources3d, empty_accumulators3d
from femnet.greens.runner import make_greens_params, run_greens, source_blocks
from femnet.greens.sources import axes, draw_sources, perpendiculars
from femnet.network.lattice3d import fcc
from femnet.network.model3d import azimuth
from femnet.network.periodic import minimum_image
from femnet.network.rods3d import make_rod_network

F = {k: i for i, k in enumerate(SHELL_FIELDS)}
PARAMS = dict(L_over_lc=5, box=2.1, n_sources=2, seed=2, lam=0.2, dim=3, nr=6, nt=4)


@pytest.fixture(scope="module")
def rods():
    net, _ = rigid_backbone(make_rod_network(5, [2.1] * 3, seed=2, lam=0.2))
    rng = np.random.default_rng(3)
    nodes, fils = draw_sources(net, rng, 3)
    perp = perpendiculars(axes(net, fils), rng)
    (pnet, nd, fl, U, Eseg, Etot), = list(source_blocks(net, nodes, fils, "cholmod", True, perp))
    return net, nodes, fils, perp, U, Etot


def test_fcc_far_field_is_the_anisotropic_continuum():
    """Hinged FCC (cubic, Zener ratio 2): node for node, the response matches the
    periodic continuum of the lattice's own measured 6 x 6 tensor to ~10 %, and
    its isotropic projection (G, nu of femnet.bulk.moduli) does not: the check
    a cubic lattice allows."""
    net = fcc(5, a=1.0, l_b=0.1)
    bs = elastic_tensor(net)
    m = moduli(bs.C)
    nodes = np.array([0, 7])
    fils = np.array([net.filament[np.nonzero((net.segments == k).any(axis=1))[0][0]] for k in nodes])
    perp = perpendiculars(axes(net, fils), np.random.default_rng(1))
    (pnet, nd, fl, U, Eseg, Etot), = list(source_blocks(net, nodes, fils, "cholmod", False, perp))
    x = minimum_image(net.points[None] - net.points[nodes][:, None], net.box)
    r = np.linalg.norm(x, axis=-1)
    f = axes(net, fils)
    u = U[:, :, :2].transpose(2, 0, 1)
    far = (r > 1.2) & (r <= 2.5)
    uc = np.einsum("snij,sj->sni", fourier_greens3d_tensor(x, net.box, bs.C, smooth=0.4), f)
    uc -= uc.mean(axis=1, keepdims=True)
    assert abs(np.sum(u[far] * uc[far]) / np.sum(uc[far] ** 2) - 1) < 0.1
    assert np.sqrt(np.sum((u[far] - uc[far]) ** 2) / np.sum(uc[far] ** 2)) < 0.15
    # the shells: the accumulators' projection onto the isotropic continuum is the direct one
    grid = Grid3D(R=2.5, nr=5, nt=4)
    acc = empty_accumulators3d(grid)
    bin_sources3d(net, nodes, fils, perp, U, Eseg, grid, acc, m["G"], m["nu"])
    ui = np.einsum("snij,sj->sni", periodic_greens3d(np.where(r[..., None] > 0, x, 1.0), net.box, m["nu"],
                                                     mu=m["G"]), f)
    ui[r == 0] = 0
    ui -= ui.mean(axis=1, keepdims=True)
    shell = (r >= 2.0) & (r < 2.5)
    direct = np.sum(u[shell] * ui[shell]) / np.sum(ui[shell] ** 2)
    tot = acc["shell"][4].sum(axis=0)
    assert tot[F["par_u_dot_uc"]] / tot[F["par_uc_sq"]] == pytest.approx(direct, rel=1e-10)
    assert abs(direct - 1) > 0.1                   # the isotropic projection misses the cubic field


def test_energy_is_half_f_dot_u(rods):
    net, nodes, fils, perp, U, Etot = rods
    S = len(nodes)
    n = axes(net, fils)
    at = U[nodes]                                  # (S, 3, 3 S)
    par = np.einsum("si,si->s", at[np.arange(S), :, np.arange(S)], n)
    prp = np.einsum("si,si->s", at[np.arange(S), :, S + np.arange(S)], perp)
    np.testing.assert_allclose(Etot[:S], 0.5 * par, rtol=1e-8)
    np.testing.assert_allclose(Etot[S:2 * S], 0.5 * prp, rtol=1e-8)
    assert np.all(np.isfinite(Etot[2 * S:])) and np.all(Etot[2 * S:] > 0)       # dipoles solved


def test_reciprocity(rods):
    net, nodes, fils, perp, U, Etot = rods
    n = axes(net, fils)
    # u_a(b) . f_b = u_b(a) . f_a for the parallel forces of sources a = 0, b = 1
    assert U[nodes[1], :, 0] @ n[1] == pytest.approx(U[nodes[0], :, 1] @ n[0], rel=1e-8)
    assert U[nodes[1], :, 3] @ perp[1] == pytest.approx(U[nodes[0], :, 4] @ perp[0], rel=1e-8)


def test_rotating_the_network_rotates_the_response(rods):
    net, nodes, fils, perp, U, Etot = rods
    R = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)        # x -> y -> z: the cube onto itself
    t = net.filament_tangent @ R.T
    rot = replace(net, points=net.points @ R.T, shift=np.rint(net.shift @ R.T).astype(np.int64),
                  end_offset=net.end_offset @ R.T, filament_tangent=t, filament_angle=azimuth(t))
    (_, _, _, U2, _, E2), = list(source_blocks(rot, nodes, fils, "cholmod", True, perp @ R.T))
    np.testing.assert_allclose(U2, np.einsum("ij,njk->nik", R, U), atol=1e-8 * np.abs(U).max())
    np.testing.assert_allclose(E2, Etot, rtol=1e-8)


def test_run_workers_bit_identical_and_resume(tmp_path):
    p = make_greens_params(**PARAMS)
    assert p["problem"] == "greens3d" and p["dim"] == 3
    a, b, c = (str(tmp_path / f"{k}.h5") for k in "abc")
    sa = run_greens(a, 2, p, workers=1, progress=False)
    sb = run_greens(b, 2, p, workers=2, progress=False)
    assert sa.n_ok == 2 and np.all(np.isfinite(sa.shell))           # networks seed 2, 3 both pruned
    assert np.array_equal(sa.shell, sb.shell) and np.array_equal(sa.scalars, sb.scalars)
    assert np.array_equal(sa.azimuth, sb.azimuth)
    run_greens(c, 1, p, workers=1, progress=False)
    sc = run_greens(c, 2, p, workers=1, progress=False)            # resumed at network 1
    assert np.array_equal(sa.shell, sc.shell) and np.array_equal(sa.energy, sc.energy)
    assert np.array_equal(sa.azimuth, sc.azimuth)
    back = Store.load(a)
    assert back.problem == "greens3d" and int(back.params["dim"]) == 3
    assert np.array_equal(back.shell, sa.shell) and np.array_equal(back.azimuth, sa.azimuth)
    with pytest.raises(FemnetError, match="greens3d run, not greens|was made with"):
        run_greens(a, 2, make_greens_params(**{**PARAMS, "dim": 2, "box": 2.5, "nt": 64}), progress=False)


def test_one_factorization_per_network(monkeypatch):
    """The backbone check, the elastic tensor and the sources share one factor of the
    backbone's stiffness (one dof map): the full-size matrix is factored once."""
    import femnet.solvers.direct as direct
    from femnet.bulk.backbone import rigid_backbone
    from femnet.greens.runner import greens3d_network, solve_sources3d
    from femnet.ensemble.grid3d import Grid3D
    p = dict(make_greens_params(**PARAMS), rod_count="exact", factor_scheme="shared")  # as a new file
    net = greens3d_network(p, 0)
    bone, report = rigid_backbone(net)
    n = report.system.dofs.n_dof
    sizes, init = [], direct.DirectSolver.__init__

    def counting(self, K, *a, **kw):
        sizes.append(K.shape[0])
        init(self, K, *a, **kw)
    monkeypatch.setattr(direct.DirectSolver, "__init__", counting)
    acc = solve_sources3d(net, p, 0, Grid3D.of(p))
    assert np.all(np.isfinite(acc["shell"]))
    # rounds with a mechanism factor twice each (the failed check, the probe); the backbone once
    assert sizes.count(n) == 1 and len([k for k in sizes if k > n]) == 2 * report.rounds


def test_cli_dim3_flags_and_3d_files(tmp_path, capsys):
    from femnet.cli import main
    out = str(tmp_path / "g.h5")
    assert main(["greens", "--dim", "3", "--box", "2.1", "-n", "1", "--sources", "1", "--cart-bins", "4",
                 "-o", out]) == 2
    assert "argument --cart-bins: 2D only" in capsys.readouterr().err
    assert main(["greens", "--box", "3", "-n", "1", "--sources", "1", "--capture", "0.01", "-o", out]) == 2
    assert "argument --capture: only with --dim 3" in capsys.readouterr().err
    run_greens(out, 1, make_greens_params(**PARAMS), workers=1, progress=False)
    assert main(["modes", out, "--csv"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# n_done=1\nr,par_proj,par_proj_se,par_rel")
    pytest.importorskip("matplotlib")
    assert main(["plot", out, "-o", str(tmp_path / "fig")]) == 0
    paths = capsys.readouterr().out.split()
    assert [os.path.basename(q) for q in paths] == ["g3d_projection.png", "g3d_a1.png", "g3d_nonaffine.png",
                                                    "g3d_azimuth.png"]
    assert all(os.path.getsize(q) > 1000 for q in paths)
    two = str(tmp_path / "g2.h5")
    run_greens(two, 1, make_greens_params(**{**PARAMS, "dim": 2, "box": 2.5, "nt": 64}), progress=False)
    assert main(["plot", out, two, "-o", str(tmp_path / "fig")]) == 2
    assert "overlays files of one kind" in capsys.readouterr().err


def test_cli_dim3_all_failed_names_why(tmp_path, capsys):
    from femnet.cli import main
    out = str(tmp_path / "g.h5")
    assert main(["greens", "--dim", "3", "--L-over-lc", "3.5", "--box", "2.1", "-n", "1", "--sources", "1",
                 "--workers", "1", "-q", "-o", out]) == 2
    assert "network 0: no cluster of rods wraps" in capsys.readouterr().err


# -- the perpendicular force in the azimuth about f from n (grid3d.AZIMUTH_FIELDS) --------------------

OLD_FILE = os.path.join(os.path.dirname(__file__), "data", "greens3d_v1.h5")    # written before `azimuth`
# the parameters it was made with (seed 1 and the rod count before the exact spacing)
OLD_PARAMS = dict(PARAMS, seed=1, n_batches=2, rod_count="uniform")


def _frame(x, f, n):
    """x_hat, e_theta, e_phi, cos theta, phi about f from n (atan2: independent of grid3d.azimuth2)."""
    r = np.linalg.norm(x, axis=-1)
    xh = x / np.where(r > 0, r, 1.0)[..., None]
    c = np.sum(xh * f, axis=-1)
    s = np.sqrt(1 - c * c)
    et = (c[..., None] * xh - f) / s[..., None]
    ep = np.cross(np.broadcast_to(f, xh.shape), xh) / s[..., None]
    phi = np.arctan2(np.sum(xh * np.cross(f, n), axis=-1), np.sum(xh * n, axis=-1))
    return r, xh, et, ep, c, phi


def _store(acc, G, grid):
    """An in-memory run of two networks with the accumulators ``acc`` each."""
    from femnet.ensemble.analysis import Ensemble
    from femnet.ensemble.grid3d import SCALAR_FIELDS3
    st = Store("unused.h5", make_greens_params(**{**PARAMS, "n_batches": 2, "box": 2 * grid.R, "nr": grid.nr,
                                                  "nt": grid.nt}))
    assert st.grid == grid
    acc["scalars"][SCALAR_FIELDS3.index("networks")] = 1
    acc["scalars"][SCALAR_FIELDS3.index("G")] = G
    for i in range(2):                        # two batches holding the same network: jackknife errors 0
        st.add(i, acc)
    return Ensemble(st)


def test_azimuthal_fit_recovers_a_synthetic_cos2phi_field():
    """A field u_q = alpha_q + beta_q cos 2phi + gamma_q sin 2phi, constants per cell, binned through
    bin_sources3d, comes back per cell to rounding for any node distribution, and its u_r part
    beta = c_l P_l^2(cos theta_cell) / (4 pi G r_cell) as the shell modes b_l = c_l rms_norm(l)."""
    from femnet.greens.shells3d import assoc2, azimuthal, azimuthal_cells, rms_norm, shells
    net = fcc(5, a=1.0, l_b=0.1)
    nodes = np.array([0, 7])
    fils = np.array([net.filament[np.nonzero((net.segments == k).any(axis=1))[0][0]] for k in nodes])
    n = axes(net, fils)
    perp = perpendiculars(n, np.random.default_rng(5))
    S, G = len(nodes), 1.7
    grid = Grid3D(R=2.5, nr=3, nt=4)
    x = minimum_image(net.points[None] - net.points[nodes][:, None], net.box)
    r, xh, et, ep, c, phi = _frame(x, perp[:, None], n[:, None])
    cell = grid.cell_index(r.ravel(), c.ravel()).reshape(r.shape)                  # (S, n)
    rng = np.random.default_rng(2)
    coef = rng.standard_normal((3, 3, grid.nr * grid.nt))                         # (component, t, cell)
    b2, b3 = 0.3, -0.7
    coef[0, 1] = ((b2 / rms_norm(2) * assoc2(2, grid.cos_centres()) + b3 / rms_norm(3)
                   * assoc2(3, grid.cos_centres()))[None] / (4 * np.pi * G * grid.r_centres()[:, None])).ravel()
    basis = np.stack([np.ones_like(phi), np.cos(2 * phi), np.sin(2 * phi)])        # (3, S, n)
    uq = np.einsum("qtsn,tsn->qsn", coef[:, :, cell], basis)
    u = uq[0][..., None] * xh + uq[1][..., None] * et + uq[2][..., None] * ep          # (S, n, 3)
    U = np.zeros((net.n_nodes, 3, 3 * S))
    U[:, :, S:2 * S] = u.transpose(1, 2, 0)
    acc = empty_accumulators3d(grid)
    bin_sources3d(net, nodes, fils, perp, U, np.zeros((net.n_segments, 2, 3 * S)), grid, acc, G, 0.25)
    ens = _store(acc, G, grid)
    cells = azimuthal_cells(ens)
    scale = 4 * np.pi * G * grid.r_centres()[:, None]
    filled = np.isfinite(cells["ur_0"])
    assert filled.sum() >= 10                                                   # cells with >= 3 nodes off axis
    for k, q in enumerate(("ur", "ut", "up")):
        for j, t in enumerate(("0", "c2", "s2")):
            want = scale * coef[k, j].reshape(grid.nr, grid.nt)
            np.testing.assert_allclose(cells[f"{q}_{t}"][filled], want[filled], rtol=1e-10, atol=1e-10)
            assert np.all(cells[f"{q}_{t}_se"][filled] == 0)
    # u . f (not of the per-cell form): the fit is the per-cell least squares on the nodes (lstsq)
    uf = np.sum(u * perp[:, None], axis=-1)
    keep = r < grid.R
    keep[np.arange(S), nodes] = False
    for k in np.nonzero(filled.ravel())[0]:
        at = keep & (cell == k)
        X = np.column_stack([np.ones(at.sum()), np.cos(2 * phi[at]), np.sin(2 * phi[at])])
        want = np.linalg.lstsq(X, uf[at], rcond=None)[0] * scale.ravel()[k // grid.nt]
        got = [cells[f"uf_{t}"].ravel()[k] for t in ("0", "c2", "s2")]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.abs(want).max())
    # the shell modes, in the shells whose every cell is filled
    az = azimuthal(ens)
    full = np.all(filled, axis=1)
    assert full.sum() >= 1
    np.testing.assert_allclose(az["perp_b_3"][full], b3, rtol=1e-10)
    np.testing.assert_allclose(az["perp_b_2"][full], b2, rtol=1e-10)
    for t in ("0", "c2", "s2"):                                 # u.f: shell means of the cells' fits
        np.testing.assert_allclose(az[f"perp_uf_{t}"][full], cells[f"uf_{t}"][full].mean(axis=1), rtol=1e-12)
        np.testing.assert_allclose(az[f"perp_uf_{t}_eq"][full], cells[f"uf_{t}"][full][:, 1:3].mean(axis=1),
                                   rtol=1e-12)                        # nt = 4: the bins centred at +-1/4
    assert shells(ens)["r"].shape == az["r"].shape


def test_rms_norm_is_the_rms_over_the_sphere():
    """b_l / a_1 is the RMS ratio: quadrature of P_l^2 cos 2phi against P_1 over the sphere."""
    from femnet.greens.shells3d import assoc2, rms_norm
    x, w = np.polynomial.legendre.leggauss(20)
    rms1 = np.sqrt(np.sum(w * x ** 2) / 2)                                      # <P_1^2> over the sphere
    for l in (2, 3):
        rms = np.sqrt(np.sum(w * assoc2(l, x) ** 2) / 2 * 0.5)                  # <cos^2 2phi> = 1/2
        assert rms_norm(l) == pytest.approx(rms / rms1, rel=1e-12)


def test_fcc_azimuthal_moments_vanish_by_symmetry_and_match_direct_sums():
    """Hinged FCC, force along [001] at a node whose axis n is [110]: the 90-degree rotation about f
    through the node maps lattice, box and load onto themselves and cos 2phi, sin 2phi onto minus
    themselves, so every m = 2 moment of network and continuum vanishes to rounding (and the mirror
    plane of n and f, phi -> -phi, the node sum of cos 2phi sin 2phi).  With a random
    perpendicular direction the accumulated moments equal the direct node sums (atan2) to 1e-10."""
    net = fcc(5, a=1.0, l_b=0.1)
    m = moduli(elastic_tensor(net).C)
    nodes = np.array([0, 0])
    fil0 = np.unique(net.filament[np.nonzero((net.segments == 0).any(axis=1))[0]])
    fils = fil0[np.abs(net.filament_tangent[fil0, 2]) < 1e-12][:1].repeat(2)   # n = (1, +-1, 0)/sqrt 2
    rng = np.random.default_rng(4)
    perp = np.array([[0.0, 0.0, 1.0], perpendiculars(axes(net, fils[:1]), rng)[0]])
    (pnet, nd, fl, U, Eseg, Etot), = list(source_blocks(net, nodes, fils, "cholmod", False, perp))
    grid = Grid3D(R=2.5, nr=5, nt=4)
    acc = [empty_accumulators3d(grid) for _ in range(2)]
    for k in range(2):
        Uk = U[:, :, [k, 2 + k, 4 + k]]
        bin_sources3d(net, nodes[k:k + 1], fils[k:k + 1], perp[k:k + 1], Uk, Eseg[:, :, [k, 2 + k, 4 + k]],
                      grid, acc[k], m["G"], m["nu"])
    from femnet.ensemble.grid3d import AZIMUTH_FIELDS
    Fa = {q: i for i, q in enumerate(AZIMUTH_FIELDS)}
    sym, rand = acc[0]["azimuth"], acc[1]["azimuth"]
    big = np.abs(acc[0]["shell"][..., [F["perp_ur"], F["perp_ut"], F["perp_uc_r"], F["perp_uc_t"]]]).max()
    moments = [q for q in AZIMUTH_FIELDS if q.startswith("perp_") and q[-3:] in ("_c2", "_s2")]
    assert len(moments) == 16
    assert np.abs(sym[..., [Fa[q] for q in moments]]).max() < 1e-9 * big
    assert np.abs(sym[..., [Fa["n_c2"], Fa["n_s2"], Fa["n_c2s2"]]]).max() < 1e-9
    assert np.abs(rand[..., [Fa[q] for q in moments]]).max() > 1e-3 * big      # not vacuous: the random one has them
    # direct node sums for the random direction
    x = minimum_image(net.points - net.points[0], net.box)
    r, xh, et, ep, c, phi = _frame(x, perp[1], axes(net, fils[1:]))
    keep = (r > 0) & (r < grid.R)
    u = U[:, :, 3]
    uc = np.einsum("nij,j->ni", periodic_greens3d(np.where(r[:, None] > 0, x, 1.0), net.box, m["nu"],
                                                  mu=m["G"]), perp[1])
    uc[r == 0] = 0
    uc -= uc.mean(axis=0)
    comps = dict(ur=np.sum(u * xh, -1), ut=np.sum(u * et, -1), up=np.sum(u * ep, -1),
                 uc_r=np.sum(uc * xh, -1), uc_t=np.sum(uc * et, -1), uc_p=np.sum(uc * ep, -1),
                 uf=u @ perp[1], uc_f=uc @ perp[1])
    tot = rand.sum(axis=(0, 1))
    for q in ("uf", "uc_f"):
        assert tot[Fa[f"perp_{q}"]] == pytest.approx(np.sum(comps[q][keep]), rel=1e-10)
    for q, v in comps.items():
        assert tot[Fa[f"perp_{q}_c2"]] == pytest.approx(np.sum((v * np.cos(2 * phi))[keep]), rel=1e-10)
        assert tot[Fa[f"perp_{q}_s2"]] == pytest.approx(np.sum((v * np.sin(2 * phi))[keep]), rel=1e-10)
    assert tot[Fa["n_c2c2"]] + tot[Fa["n_s2s2"]] == pytest.approx(keep.sum(), rel=1e-12)   # no node on the axis
    # the m = 0 sums stay shell's: the network's own radial sum
    assert acc[1]["shell"][..., F["perp_ur"]].sum() == pytest.approx(comps["ur"][keep].sum(), rel=1e-10)


def test_old_file_without_azimuth_reads_resumes_and_reports(tmp_path, capsys):
    """A file written before the azimuthal moments (tests/data/greens3d_v1.h5, femnet at 7eb6b40, the
    parameters OLD_PARAMS, one network) reads, prints its tables with one line saying the azimuthal
    part is absent, resumes without it, and a new run of the same network has the same shell sums
    plus the azimuth dataset."""
    import importlib.util
    import shutil

    import h5py

    from femnet.cli import main
    old = Store.load(OLD_FILE)
    assert old.absent == {"azimuth"} and old.azimuth is None and old.n_ok == 1
    assert main(["modes", OLD_FILE]) == 0
    text = capsys.readouterr().out
    assert text.rstrip().endswith("no azimuthal part (dataset 'azimuth' absent: the file was written "
                                  "before it was added)")
    assert "b3_perp" not in text
    assert main(["modes", OLD_FILE, "--csv"]) == 0
    out = capsys.readouterr()
    assert "perp_b_3" not in out.out and out.err.count("\n") == 1 and "no azimuthal part" in out.err
    old_head = out.out.splitlines()[1].split(",")
    assert main(["modes", OLD_FILE, "--json"]) == 0
    import json
    d = json.loads(capsys.readouterr().out)
    assert d["azimuthal"] is None and d["azimuthal_cells"] is None and "absent" in d["azimuthal_absent"]
    new = str(tmp_path / "new.h5")
    s = run_greens(new, 1, make_greens_params(**OLD_PARAMS), workers=1, progress=False)
    # the same sums to rounding (another CPU's kernels round differently: measured 1.2e-10 of the
    # largest scalar between the machine that wrote the file and an AMD EPYC with AVX-512)
    for a, b in ((s.shell, old.shell), (s.scalars, old.scalars)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(b).max())
    assert not s.absent and np.abs(s.azimuth).sum() > 0
    with h5py.File(new) as f:
        assert json.loads(f["azimuth"].attrs["fields"])[:2] == ["n_c2", "n_s2"]
    assert main(["modes", new]) == 0
    assert "b3_perp" in capsys.readouterr().out
    assert main(["modes", new, "--csv"]) == 0
    head = capsys.readouterr().out.splitlines()[1].split(",")
    assert head[-30:] == ["perp_b_2", "perp_b_2_se", "perp_bc_2", "perp_bc_2_se", "perp_b_3", "perp_b_3_se",
                          "perp_bc_3", "perp_bc_3_se", "perp_bs_3", "perp_bs_3_se", "perp_uf_0", "perp_uf_0_se",
                          "perp_ucf_0", "perp_ucf_0_se", "perp_uf_c2", "perp_uf_c2_se", "perp_ucf_c2",
                          "perp_ucf_c2_se", "perp_uf_s2", "perp_uf_s2_se"] + [
        f"perp_{q}_eq{e}" for q in ("uf_0", "ucf_0", "uf_c2", "ucf_c2", "uf_s2") for e in ("", "_se")]
    assert head[:-30] == old_head                                   # the columns before stay as they were
    res = str(tmp_path / "old.h5")
    shutil.copy(OLD_FILE, res)
    # resumed as the command line does (rod_count left to the file): its own rod count, "uniform",
    # not the new default, so the second network is the one the old code made
    r2 = run_greens(res, 2, make_greens_params(**dict(OLD_PARAMS, rod_count=None)), workers=1, progress=False)
    assert r2.n_done == 2 and r2.absent == {"azimuth"} and r2.params["rod_count"] == "uniform"
    ref = run_greens(str(tmp_path / "ref.h5"), 2, make_greens_params(**OLD_PARAMS), workers=1, progress=False)
    for a, b in ((r2.shell, ref.shell), (r2.scalars, ref.scalars)):         # the file's network + a new one
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(b).max())
    with h5py.File(res) as f:
        assert "azimuth" not in f and f["shell"].shape[0] == 2 and f.attrs["rod_count"] == "uniform"
    with pytest.raises(FemnetError, match="made with rod_count = 'uniform', not 'exact'"):
        run_greens(res, 3, make_greens_params(**dict(OLD_PARAMS, rod_count="exact")), workers=1, progress=False)
    assert Store.load(new).params["rod_count"] == "uniform"
    fresh = run_greens(str(tmp_path / "fresh.h5"), 1, make_greens_params(**PARAMS), workers=1, progress=False)
    assert fresh.params["rod_count"] == "exact"                      # a new file: the exact spacing
    # one factorization per network in new files; the old file keeps its scheme on resume, and
    # its second network (per-stage scheme) equals the shared-factor run above to rounding
    assert r2.params["factor_scheme"] == "per-stage" and fresh.params["factor_scheme"] == "shared"
    if importlib.util.find_spec("matplotlib") is not None:        # the old file plots, without the azimuth figure
        assert main(["plot", OLD_FILE, "-o", str(tmp_path / "fig")]) == 0
        assert [os.path.basename(q) for q in capsys.readouterr().out.split()] == [
            "g3d_projection.png", "g3d_a1.png", "g3d_nonaffine.png"]
        assert main(["plot", OLD_FILE, new, "-o", str(tmp_path / "fig2")]) == 0     # mixed: drawn for the new
        assert capsys.readouterr().out.split()[-1].endswith("g3d_azimuth.png")


def test_azimuth_reversing_the_perpendicular_force(rods):
    """Random rods: the force -f gives the field -u (linearity); about -f, theta -> pi - theta
    (cells mirrored in cos theta) and phi -> -phi, so every azimuthal sum maps onto +- itself with the
    sign of its component (u_r odd; u_theta, u_phi, u.f even) times that of its factor (sin 2phi odd)."""
    from femnet.ensemble.grid3d import AZIMUTH_FIELDS
    net, nodes, fils, perp, U, Etot = rods
    S = len(nodes)
    grid = Grid3D(R=1.05, nr=3, nt=4)
    E0 = np.zeros((net.n_segments, 2, 3 * S))
    a, b = empty_accumulators3d(grid), empty_accumulators3d(grid)
    bin_sources3d(net, nodes, fils, perp, U, E0, grid, a, 1.3, 0.25)
    U2 = U.copy()
    U2[:, :, S:2 * S] *= -1
    bin_sources3d(net, nodes, fils, -perp, U2, E0, grid, b, 1.3, 0.25)
    odd_u = ("_ur_", "_uc_r_")
    for k, q in enumerate(AZIMUTH_FIELDS):
        sign = (-1 if any(t in q + "_" for t in odd_u) else 1) * (-1 if q.endswith("s2") and q != "n_s2s2" else 1)
        want = sign * a["azimuth"][:, ::-1, k]
        np.testing.assert_allclose(b["azimuth"][..., k], want, rtol=1e-9,
                                   atol=1e-12 * np.abs(a["azimuth"][..., k]).max(), err_msg=q)
    assert np.abs(a["azimuth"][..., AZIMUTH_FIELDS.index("perp_uf_s2")]).max() > 0
