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
    run_greens(c, 1, p, workers=1, progress=False)
    sc = run_greens(c, 2, p, workers=1, progress=False)            # resumed at network 1
    assert np.array_equal(sa.shell, sc.shell) and np.array_equal(sa.energy, sc.energy)
    back = Store.load(a)
    assert back.problem == "greens3d" and int(back.params["dim"]) == 3
    assert np.array_equal(back.shell, sa.shell)
    with pytest.raises(FemnetError, match="greens3d run, not greens|was made with"):
        run_greens(a, 2, make_greens_params(**{**PARAMS, "dim": 2, "box": 2.5, "nt": 64}), progress=False)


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
    assert [os.path.basename(q) for q in paths] == ["g3d_projection.png", "g3d_a1.png", "g3d_nonaffine.png"]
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
