"""``femnet view``: the deformed, coloured mesh it draws, off-screen screenshots, missing fields."""

import os

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from femnet.cli import main  # noqa: E402
from femnet.errors import FemnetError  # noqa: E402
from femnet.io.npz import load_solution  # noqa: E402
from femnet.plot.network import auto_scale  # noqa: E402
from femnet.plot.view import deformed_mesh  # noqa: E402


@pytest.fixture(scope="module")
def sol(tmp_path_factory):
    d = tmp_path_factory.mktemp("view")
    net, npz, vtu = str(d / "net.npz"), str(d / "sol.npz"), str(d / "sol.vtu")
    assert main(["network", "--R", "0.6", "--seed", "3", "-o", net]) == 0
    assert main(["solve", net, "--angle", "90", "-o", npz, "--vtu", vtu]) == 0
    return dict(dir=d, npz=npz, vtu=vtu)


def without_keys(src, dst, keys):
    """The file without ``keys`` (npz) or cell data ``keys`` (VTU)."""
    if str(src).endswith(".vtu"):
        import meshio
        m = meshio.read(src)
        for k in keys:
            m.cell_data.pop(k, None)
        m.write(dst)
        return str(dst)
    with np.load(src, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files if k not in keys}
    np.savez(dst, **d)
    return str(dst)


def with_axial_force(src, dst):
    """The solution plus an ``axial_force`` (m,) key (the lead's issue 10 adds it)."""
    with np.load(src, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    d["axial_force"] = np.linspace(-2.0, 1.0, len(d["segments"]))
    np.savez(dst, **d)
    return str(dst)


def test_auto_scale_closed_form():
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]])
    u = np.array([[0.0, 0.0], [0.3, 0.4], [0.0, 0.1]])      # largest |u| = 0.5, size 2
    assert np.isclose(auto_scale(pts, u), 0.05 * 2 / 0.5)
    assert np.isclose(np.max(np.hypot(*(auto_scale(pts, u) * u).T)), 0.05 * 2)
    assert auto_scale(pts, np.zeros_like(u)) == 1.0


@pytest.mark.parametrize("kind", ["npz", "vtu"])
def test_mesh_is_moved_by_scale_u_and_coloured_by_the_field(sol, kind):
    net, data = load_solution(sol["npz"])
    u = data["displacement"]
    mesh, boundary, info = deformed_mesh(sol[kind], "displacement", scale=0.3)
    np.testing.assert_allclose(mesh.points[:, :2], net.points + 0.3 * u, atol=1e-6)
    assert mesh.n_cells == net.n_segments and np.array_equal(boundary, net.boundary)
    vals = mesh.point_data[info["title"]]
    mag = np.hypot(*u.T)
    low = np.percentile(mag[mag > 0], 2)
    np.testing.assert_allclose(vals, np.clip(mag, low, None), rtol=1e-6)
    # default scale: the largest displacement becomes 5 % of the network's size
    mesh, _, info = deformed_mesh(sol[kind], "bend_energy")
    shift = np.hypot(*(mesh.points[:, :2] - net.points).T).max()
    assert np.isclose(shift, 0.05 * np.ptp(net.points, axis=0).max(), rtol=1e-5)
    e = mesh.cell_data[info["title"]]
    assert e.shape == (net.n_segments,) and info["kw"]["log_scale"]
    np.testing.assert_allclose(e[e > e.min()], data["bend_energy"][e > e.min()], rtol=1e-6)


def test_axial_force_from_npz_and_vtu(sol, tmp_path):
    import meshio
    npz = with_axial_force(sol["npz"], tmp_path / "af.npz")
    mesh, _, info = deformed_mesh(npz, "axial_force")
    f = mesh.cell_data[info["title"]]
    assert np.allclose(f, np.linspace(-2.0, 1.0, mesh.n_cells))
    assert info["kw"]["clim"] == (-2.0, 2.0) and info["kw"]["cmap"] == "coolwarm"
    m = meshio.read(sol["vtu"])
    m.cell_data["axial_force"] = [np.linspace(0.0, 1.0, len(m.cells[0].data))]
    m.write(tmp_path / "af.vtu")
    mesh, _, info = deformed_mesh(str(tmp_path / "af.vtu"), "axial_force")
    assert np.allclose(mesh.cell_data[info["title"]], np.linspace(0.0, 1.0, mesh.n_cells))


def test_missing_field_names_the_available_ones(sol, tmp_path, capsys):
    npz = without_keys(sol["npz"], tmp_path / "no_af.npz", ["axial_force"])
    with pytest.raises(FemnetError, match="available: displacement, stretch_energy, bend_energy"):
        deformed_mesh(npz, "axial_force")
    vtu = without_keys(sol["vtu"], tmp_path / "no_af.vtu", ["axial_force"])
    shot = tmp_path / "x.png"
    capsys.readouterr()
    assert main(["view", vtu, "--field", "axial_force", "--screenshot", str(shot)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("femnet: error:") and "available:" in err[0]
    assert not shot.exists()


@pytest.mark.parametrize("field", ["displacement", "stretch_energy", "axial_force"])
def test_screenshot_off_screen(sol, tmp_path, field, capsys):
    from matplotlib.image import imread
    src = with_axial_force(sol["npz"], tmp_path / "af.npz")
    shot = tmp_path / f"{field}.png"
    assert main(["view", src, "--field", field, "--screenshot", str(shot)]) == 0
    assert os.listdir(tmp_path) == ["af.npz", shot.name]      # no temporary left
    img = imread(shot)
    assert img.shape[:2] == (1000, 1150)
    # a coloured picture, not a blank window: many distinct colours, white background
    colours = np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 100
    assert np.mean(np.all(img[..., :3] > 0.98, axis=-1)) > 0.5


def test_bad_files_refused(sol, tmp_path, capsys):
    (tmp_path / "junk.vtu").write_text("<VTKFile><nonsense")
    for argv in (["view", str(tmp_path / "junk.vtu")], ["view", str(tmp_path / "nope.npz")],
                 ["view", sol["npz"], "--scale", "-1"], ["view", sol["npz"], "--field", "x"],
                 ["view", sol["npz"], "--screenshot", str(tmp_path / "no" / "x.png")]):
        capsys.readouterr()
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("femnet: error:"), (argv, err)
    assert sorted(os.listdir(tmp_path)) == ["junk.vtu"]


def test_view_problem_solution(tmp_path):
    """A solved problem file (member forces, NaN for contracted segments) is viewable."""
    import json
    doc = {"femnet_problem": 1, "nodes": [[0, 0], [0.5, 0], [0.5 + 1e-4, 0], [1, 0]],
           "material": {"mu": 1.0, "kappa": 1e-2}, "fibres": [{"nodes": [0, 1, 2, 3]}],
           "supports": [{"node": 0, "fix": ["x", "y", "theta"]}],
           "loads": [{"node": 3, "force": [0.1, 0.01]}]}
    (tmp_path / "p.json").write_text(json.dumps(doc))
    npz, vtu = str(tmp_path / "s.npz"), str(tmp_path / "s.vtu")
    assert main(["solve", str(tmp_path / "p.json"), "--min-segment", "1e-3", "-o", npz,
                 "--vtu", vtu]) == 0
    for path in (npz, vtu):
        mesh, _, info = deformed_mesh(path, "axial_force")
        f = mesh.cell_data[info["title"]]
        np.testing.assert_allclose(f[[0, 2]], 0.1, rtol=1e-8)     # tension in the bar
        assert f[1] == 0.0                                        # the contracted segment
