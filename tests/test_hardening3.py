"""Hardening III (issue 35): no damaged file reused, no option ignored, nothing left behind.

Each refusal: one line ``femnet: error: ...`` naming the argument, key or file, exit
status 2, nothing written.  Commands run in-process unless a resource limit needs a
process of its own.
"""

import os
import shutil

import h5py
import numpy as np
import pytest

from femnet.cli import main
from femnet.ensemble.store import Store
from femnet.greens.runner import make_greens_params, run_greens
from tests.test_hardening import one_line

#: the tiny 3D greens run of tests/test_greens3d.py (one network ~1 s)
G3 = dict(L_over_lc=5, box=2.1, n_sources=2, seed=2, lam=0.2, dim=3, nr=6, nt=4)
G3_CLI = ["greens", "--dim", "3", "--L-over-lc", "5", "--lambda-over-L", "0.2", "--box", "2.1",
          "--sources", "2", "--seed", "2", "--workers", "1", "-q"]
#: the tiny shear run of tests/test_shear_store.py (~0.5 s per network)
SHEAR = ["shear", "--L-over-lc", "8", "--lambda-over-L", "0.191", "--box", "2.1", "--seed", "1",
         "--strain-max", "0.1", "--steps", "3", "--log-from", "1e-3", "--workers", "1", "-q"]
OLD_GREENS3D = os.path.join(os.path.dirname(__file__), "data", "greens3d_v1.h5")


# -- damaged resume files ------------------------------------------------------------------------
def _edit(path, fn):
    with h5py.File(path, "a") as f:
        fn(f)


def test_damaged_greens3d_file_is_refused_not_resumed(tmp_path, capsys):
    """A greens 3D file whose networks-done count or sums were edited is refused on resume
    and on reading (before: resumed with rc 0, networks counted twice or claimed without data)."""
    good = str(tmp_path / "good.h5")
    run_greens(good, 1, make_greens_params(**G3), workers=1, progress=False)
    assert Store.load(good).n_done == 1
    edits = {"n_done": lambda f: f.attrs.__setitem__("n_done", 2),
             "n_ok": lambda f: f.attrs.__setitem__("n_ok", 0),
             "shell": lambda f: f["shell"].__setitem__((0, 0, 0, 0), f["shell"][0, 0, 0, 0] + 1)}
    for name, edit in edits.items():
        bad = str(tmp_path / f"{name}.h5")
        shutil.copy(good, bad)
        _edit(bad, edit)
        before = open(bad, "rb").read()
        line = one_line(capsys, [*G3_CLI, "-n", "3", "-o", bad])
        assert f"{bad}: damaged femnet ensemble file" in line and "checksum" in line, line
        assert open(bad, "rb").read() == before                         # left as it was
        one_line(capsys, ["modes", bad])
    # the file as written resumes
    assert main([*G3_CLI, "-n", "2", "-o", good]) == 0
    assert Store.load(good).n_done == 2
    # a file written before the checksum existed keeps reading and resuming (and gains one)
    old = str(tmp_path / "old.h5")
    shutil.copy(OLD_GREENS3D, old)
    with h5py.File(old, "r") as f:
        assert "checksum" not in f.attrs
    assert Store.load(old).n_done == 1
    assert main(["modes", old]) == 0
    s = run_greens(old, 1, make_greens_params(**dict(G3, seed=1, n_batches=2, rod_count=None)),
                   progress=False)
    assert s.n_done == 1
    with h5py.File(old, "r") as f:
        assert f.attrs["checksum"].startswith("sha256:")


def test_damaged_shear_file_is_refused_not_resumed(tmp_path, capsys):
    good = str(tmp_path / "good.h5")
    assert main([*SHEAR, "-n", "1", "-o", good]) == 0
    capsys.readouterr()
    edits = {"curve": lambda f: f["network_stress"].__setitem__((0, 1), 5.0),
             "table": lambda f: f["table"].__setitem__((1, 1), 5.0),
             "n_ok": lambda f: f.attrs.__setitem__("n_ok", 0)}
    for name, edit in edits.items():
        bad = str(tmp_path / f"{name}.h5")
        shutil.copy(good, bad)
        _edit(bad, edit)
        line = one_line(capsys, [*SHEAR, "-n", "2", "-o", bad])
        assert f"{bad}: damaged femnet shear file" in line and "checksum" in line, line
    assert main([*SHEAR, "-n", "1", "-o", good]) == 0             # the file as written
    # a file without the checksum (as written before it existed) reads
    _edit(good, lambda f: f.attrs.__delitem__("checksum"))
    assert main([*SHEAR, "-n", "1", "-o", good]) == 0
