"""Files (npz, VTU) and the command line contract of network/solve/demo."""

import subprocess
import sys

import numpy as np
import pytest

from femnet.errors import FemnetError
from femnet.frame.response import solve
from femnet.io.npz import load_network, load_solution, save_network, save_solution


def femnet(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "femnet", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_network_roundtrip_plain_numpy(tmp_path, ref_net):
    p = tmp_path / "net.npz"
    save_network(p, ref_net)
    raw = np.load(p, allow_pickle=False)
    for key in ("points", "segments", "filament", "boundary", "origin", "L", "l_c", "l_b",
                "kappa", "mu", "R", "seed", "femnet_version"):
        assert key in raw.files
    assert raw["points"].shape == (ref_net.n_nodes, 2) and raw["segments"].dtype.kind == "i"
    back = load_network(p)
    for key in ("points", "segments", "filament", "boundary", "origin_filaments"):
        assert np.array_equal(getattr(back, key), getattr(ref_net, key))
    assert back.origin == ref_net.origin and back.l_b == ref_net.l_b


def test_solution_file_and_vtu(tmp_path, ref_net):
    import meshio
    from femnet.io.vtu import write_vtu
    (sol,) = solve(ref_net, [("monopole", {"angle": 90})], members=True)
    save_solution(tmp_path / "s.npz", sol)
    net, data = load_solution(tmp_path / "s.npz")
    assert data["load"] == {"load": "monopole", "angle_deg": 90.0, "f": 1.0}
    assert np.array_equal(data["displacement"], sol.displacement)
    assert data["stretch_energy"].shape == (net.n_segments,)
    for key in ("points", "segments", "filament", "boundary", "filament_angle", "origin_filaments"):
        assert np.array_equal(getattr(net, key), getattr(ref_net, key))
    assert (net.origin, net.seed, net.l_b, net.L_over_lc) == (ref_net.origin, ref_net.seed,
                                                              ref_net.l_b, ref_net.L_over_lc)
    f = data["applied_force"]
    np.testing.assert_allclose(0.5 * np.sum(f * data["displacement"]),
                               data["stretch_energy"].sum() + data["bend_energy"].sum(), rtol=1e-10)
    write_vtu(tmp_path / "s.vtu", ref_net, sol)
    m = meshio.read(tmp_path / "s.vtu")
    assert m.cells_dict["line"].shape == (ref_net.n_segments, 2)
    np.testing.assert_allclose(m.point_data["displacement"][:, :2], sol.displacement)
    np.testing.assert_allclose(m.cell_data["bend_energy"][0], sol.bend_energy)
    np.testing.assert_allclose(m.cell_data["axial_force"][0], sol.axial_force)
    np.testing.assert_array_equal(m.cell_data["fibre"][0], ref_net.filament)
    write_vtu(tmp_path / "q.vtu", ref_net, sol, midpoints=True)
    q = meshio.read(tmp_path / "q.vtu")
    assert q.cells_dict["line3"].shape == (ref_net.n_segments, 3)


def test_foreign_files_are_refused(tmp_path):
    np.savez(tmp_path / "other.npz", a=np.arange(3))
    (tmp_path / "junk.npz").write_text("not a zip")
    obj = np.array([{"evil": 1}], dtype=object)
    np.save(tmp_path / "pickled.npy", obj, allow_pickle=True)
    for name in ("other.npz", "junk.npz", "pickled.npy", "missing.npz"):
        with pytest.raises(FemnetError):
            load_network(tmp_path / name)


def test_cli_network_solve_roundtrip(tmp_path):
    r = femnet("network", "--L-over-lc", "20", "--lambda-over-L", "0.2", "--R", "0.7",
               "--seed", "3", "-o", str(tmp_path / "net.npz"))
    assert r.returncode == 0, r.stderr
    for args in (["--load", "monopole", "--angle", "90", "--vtu", str(tmp_path / "s.vtu")],
                 ["--load", "dipole"]):
        r = femnet("solve", str(tmp_path / "net.npz"), *args, "-o", str(tmp_path / "s.npz"))
        assert r.returncode == 0, r.stderr
        assert "residual" in r.stdout
    net, data = load_solution(tmp_path / "s.npz")
    assert data["load"]["load"] == "dipole" and not data["applied_force"].any()
    # plain npz by default, zlib with --compress; the same arrays either way
    r = femnet("solve", str(tmp_path / "net.npz"), "--load", "dipole", "--compress",
               "-o", str(tmp_path / "c.npz"))
    assert r.returncode == 0, r.stderr
    import zipfile
    for name, kind in (("s.npz", zipfile.ZIP_STORED), ("c.npz", zipfile.ZIP_DEFLATED)):
        with zipfile.ZipFile(tmp_path / name) as z:
            assert {i.compress_type for i in z.infolist()} == {kind}
    _, comp = load_solution(tmp_path / "c.npz")
    np.testing.assert_array_equal(comp["displacement"], data["displacement"])
    r = femnet("network", "--l-b", "1e-3", "--R", "0.5", "--seed", "1", "-o", str(tmp_path / "b.npz"))
    assert r.returncode == 0 and np.isclose(load_network(tmp_path / "b.npz").l_b, 1e-3)


def test_solve_tells_a_network_from_a_problem_by_content(tmp_path, ref_net):
    """``femnet solve`` reads a network npz or a problem file whatever their names
    (femnet.io.models.read_model), and solves each as under its usual name."""
    import shutil

    from femnet.io.problemfile import write_problem
    from femnet.problem.convert import network_to_problem
    save_network(tmp_path / "net.npz", ref_net)
    shutil.copy(tmp_path / "net.npz", tmp_path / "net.data")
    prob = network_to_problem(ref_net)
    prob.force[ref_net.origin] = [0.0, 1.0]
    write_problem(tmp_path / "p.json", prob)
    shutil.copy(tmp_path / "p.json", tmp_path / "p.txt")
    for a, b in (("net.npz", "net.data"), ("p.json", "p.txt")):
        outs = []
        for name in (a, b):
            r = femnet("solve", str(tmp_path / name), "-o", str(tmp_path / f"{name}.sol.npz"))
            assert r.returncode == 0, r.stderr
            outs.append(load_solution(tmp_path / f"{name}.sol.npz")[1]["displacement"])
        np.testing.assert_array_equal(*outs)


def test_one_public_solve(ref_net):
    """``femnet.solve``: a problem under its own loads (one Solution), any model under
    ``loads`` (one Solution per load, one factorization); a network has no loads of its own."""
    import femnet
    from femnet.problem.convert import network_to_problem
    loads = [("monopole", {"angle": 90}), ("dipole", {})]
    got = femnet.solve(ref_net, loads=loads)
    ref = solve(ref_net, loads)
    for a, b in zip(got, ref):
        np.testing.assert_array_equal(a.displacement, b.displacement)
    with pytest.raises(FemnetError, match="^loads: a Network has no loads of its own"):
        femnet.solve(ref_net)
    prob = network_to_problem(ref_net)
    prob.force[ref_net.origin] = [0.0, 1.0]
    sol = femnet.solve(prob)
    assert sol.source is prob and sol.reaction is not None
    with pytest.raises(FemnetError, match="^min_length contracts"):
        femnet.solve(ref_net, loads=loads, min_length=1e-3)


@pytest.mark.parametrize("args", [
    ["network", "--R", "-1"],
    ["network", "--L", "0"],
    ["network", "--lambda-over-L", "-0.1"],
    ["network", "--L-over-lc", "3.5", "--R", "5"],
    ["network", "--L-over-lc", "2"],
    ["solve", "does-not-exist.npz"],
    ["solve", "junk.npz"],
    ["solve", "net.npz", "--solver", "nonsense"],
])
def test_cli_bad_input_one_line_error(tmp_path, args):
    (tmp_path / "junk.npz").write_text("garbage")
    if "net.npz" in args:
        assert femnet("network", "--R", "0.5", "-o", "net.npz", cwd=tmp_path).returncode == 0
    r = femnet(*args, cwd=tmp_path)
    assert r.returncode != 0
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("femnet: error:"), r.stderr


def test_demo_writes_picture(tmp_path):
    pytest.importorskip("matplotlib")
    r = femnet("demo", "-o", "demo.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "demo.png").stat().st_size > 10000
    assert "monopole" in r.stdout and "dipole" in r.stdout
    r = femnet("demo", "-o", "demo_noext", cwd=tmp_path)              # no extension: a PNG
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "demo_noext").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = femnet("demo", "-o", "demo.xyz", cwd=tmp_path)
    assert r.returncode != 0 and "Traceback" not in r.stderr and not (tmp_path / "demo.xyz").exists()
    assert r.stderr.strip().count("\n") == 0 and "cannot write a picture of type 'xyz'" in r.stderr


def test_pyvista_opens_vtu_and_renders_offscreen(tmp_path):
    pv = pytest.importorskip("pyvista")
    from pathlib import Path
    script = Path(__file__).resolve().parents[1] / "examples" / "08_render_vtu_pyvista.py"
    r = subprocess.run([sys.executable, str(script), "-o", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "WARN" not in r.stderr and "X server" not in r.stderr, r.stderr   # off-screen, quietly
    mesh = pv.read(tmp_path / "network.vtu")
    assert mesh.n_cells > 1000 and "displacement" in mesh.point_data
    assert (tmp_path / "network.png").stat().st_size > 20000


def test_output_piped_into_a_closed_pipe_is_not_an_error():
    p = subprocess.Popen([sys.executable, "-m", "femnet", "continuum", "--nr", "2000", "--csv"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.readline()
    p.stdout.close()          # like `| head -1`; 2000 rows (160 kB) overflow the pipe buffer
    err = p.stderr.read().decode()
    assert p.wait() == 0 and "Traceback" not in err
