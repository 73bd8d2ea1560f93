"""The distributed engine (femnet.solvers.petsc): PETSc's MUMPS and GAMG-CG
give the CHOLMOD answer, in one process and under ``mpiexec -n 2``, through
``femnet solve`` and ``femnet bulk --dim 3``.  Skipped where petsc4py (or
mpiexec) is absent; ``.ci/run`` installs them."""

import importlib.util
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from femnet.cli import main
from femnet.errors import FemnetError

pytestmark = pytest.mark.skipif(importlib.util.find_spec("petsc4py") is None,
                                reason="petsc4py not installed (pip install femnet[petsc])")
MPIEXEC = shutil.which("mpiexec")


def mpirun(args, n=2):
    """``python args`` (e.g. ``-m femnet ...``) under ``mpiexec -n n`` (as root where CI runs as root)."""
    if MPIEXEC is None:
        pytest.skip("mpiexec not installed")
    cmd = [MPIEXEC, "-n", str(n)] + (["--allow-run-as-root", "--oversubscribe"]
                                     if os.geteuid() == 0 else []) + [sys.executable] + args
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)


def problem(tmp_path):
    from femnet.problem import Problem
    from tests.test_problem3d import frame3d
    path = tmp_path / "p.json"
    frame3d().write(str(path))
    assert Problem.read(str(path)).dim == 3
    return path


def test_solver_agrees_with_cholmod_in_one_process():
    from femnet.bulk.tensor import bulk_dofs
    from femnet.frame.assembly import element_system
    from femnet.frame.nullspace import network_rigid_body_modes
    from femnet.network import simple_cubic
    from femnet.network.lattice3d import Welded
    from femnet.solvers import make_solver
    net = Welded(simple_cubic(5, l_b=0.05))
    dofs, _ = bulk_dofs(net)
    K = element_system(net, dofs)
    f = np.zeros((dofs.n_dof, 2))
    f[dofs.trans[7, 1], 0] = f[dofs.trans[3, 2], 1] = 1.0
    ref, _ = make_solver(K, ("cholmod", {})).solve(f)
    for method in ("mumps", "gamg"):
        x, info = make_solver(K, ("petsc", {"method": method, "B": network_rigid_body_modes(net, dofs)})).solve(f)
        assert np.max(info.residual) <= 1e-10 and info.method == f"petsc-{method}"
        e = x - ref
        assert np.all(np.sqrt(np.einsum("ij,ij->j", e, K @ e) / np.einsum("ij,ij->j", f, ref)) < 1e-8)


def test_floppy_refused_and_gamg_bounded():
    import scipy.sparse as sp
    from femnet.errors import FloppyNetworkError, IllConditionedError
    from femnet.solvers import make_solver
    n = 50
    L = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tolil()
    L[0, 0] = L[n - 1, n - 1] = 1.0                     # a free chain: constants are a zero mode
    with pytest.raises(FloppyNetworkError, match="singular"):
        make_solver(L.tocsr(), ("petsc", {"method": "mumps"})).solve(np.r_[1.0, np.zeros(n - 2), -1.0])
    K = sp.diags([-np.ones(n - 1), 2.0001 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsr()
    with pytest.raises(IllConditionedError, match=r"stopped after 2 iterations .*bound 2"):
        make_solver(K, ("petsc", {"method": "gamg", "maxiter": 2, "check_floppy": False})).solve(np.ones(n))


def test_femnet_solve_under_mpiexec_matches_cholmod(tmp_path):
    path = problem(tmp_path)
    ref, got = tmp_path / "ref.npz", tmp_path / "got.npz"
    assert main(["solve", str(path), "-o", str(ref)]) == 0
    for engine in ("petsc", "petsc-gamg"):
        r = mpirun(["-m", "femnet", "solve", str(path), "--engine", engine, "-o", str(got)])
        assert r.returncode == 0, r.stderr
        assert r.stdout.count("energy") == 1                         # rank 0 alone prints
        a, b = np.load(ref), np.load(got)
        for key in ("displacement", "rotation", "axial_force", "end_moment"):
            np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-8 * np.abs(a[key]).max())


def test_femnet_bulk_dim3_under_mpiexec_matches_cholmod(tmp_path):
    args = ["bulk", "--dim", "3", "--L-over-lc", "5", "--box", "2.1", "--lambda-over-L", "0.2", "-n", "1"]
    assert main(args + ["-o", str(tmp_path / "ref.csv")]) == 0
    r = mpirun(["-m", "femnet"] + args + ["--engine", "petsc", "-o", str(tmp_path / "got.csv")])
    assert r.returncode == 0, r.stderr
    rows = []
    for f in ("ref.csv", "got.csv"):
        lines = [ln.split(",") for ln in (tmp_path / f).read_text().splitlines() if not ln.startswith("#")]
        rows.append(dict(zip(lines[0], lines[1])))
    assert rows[1]["status"] == rows[0]["status"]
    for k in ("G", "K", "E", "nu"):                # the table's 6 digits (a regularised network)
        assert float(rows[1][k]) == pytest.approx(float(rows[0][k]), rel=2e-6)


#: a rods network without zero modes: the rigid backbone of seed 2 (a regularised tensor is
#: only as accurate as the regularisation: CHOLMOD's AMD and nested-dissection factors give
#: two such tensors 3.7e-7 apart, L/l_c 5, box 2.1, seed 1)
BACKBONE = ("from femnet.bulk.ensemble import make_network; from femnet.bulk.backbone import rigid_backbone; "
            "net = rigid_backbone(make_network(5.0, [2.1] * 3, 2, dim=3, lam=0.2, min_segment=1e-3))[0]")


def test_strain_solutions_under_mpiexec_match_cholmod_to_1e_8(tmp_path):
    code = ("import numpy as np, sys; from femnet.bulk.tensor import elastic_tensor; "
            "from femnet.solvers.petsc import is_root; " + BACKBONE + "; "
            "s = elastic_tensor(net, ('petsc', {}), keep_solution=True); assert s.status == 'ok'; "
            "is_root() and np.savez(sys.argv[1], C=s.C, X=s.X)")
    out = tmp_path / "C.npz"
    r = mpirun(["-c", code, str(out)])
    assert r.returncode == 0, r.stdout + r.stderr
    from femnet.bulk.tensor import elastic_tensor
    scope = {}
    exec(BACKBONE, scope)
    ref = elastic_tensor(scope["net"], ("cholmod", {}), keep_solution=True)
    got = np.load(out)
    assert ref.status == "ok"
    # the strain solutions to 1e-8 (measured 3e-10); the tensor to 1e-7: CHOLMOD's own AMD
    # and nested-dissection factors give tensors 3.0e-8 apart here (the energy sums' rounding)
    assert np.max(np.abs(got["X"] - ref.X)) <= 1e-8 * np.max(np.abs(ref.X))
    assert np.max(np.abs(got["C"] - ref.C)) <= 1e-7 * np.max(np.abs(ref.C))


def test_engine_errors_in_one_line(tmp_path, capsys):
    path = problem(tmp_path)
    assert main(["solve", str(path), "--engine", "petsc", "--nonlinear", "-o", str(tmp_path / "x.npz")]) == 2
    assert "--nonlinear applies to femnet's own solvers, not --engine petsc" in capsys.readouterr().err
    with pytest.raises(FemnetError, match="argument engine"):
        from femnet.solvers.petsc import engine_solver
        engine_solver("mpi", ("cholmod", {}))
