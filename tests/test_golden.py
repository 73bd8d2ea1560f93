"""Every command not in ``tests/data/reference`` gives, to 1e-12, the numbers it gave before issue 31.

``tests/data/golden`` holds the outputs of ``make_golden.sh`` written on this
machine by the code before issue 31 (3D problems and networks, bulk 3D and
lattices, greens 3D and without dipoles, active loads on discs and boxes,
shear to npz and HDF5, VTU files, a contracted problem, a problem far from
unit scales, AMG).  The test runs the same script in a scratch folder and
compares every array to 1e-12 of its largest entry (npz, HDF5, VTU through
meshio), the tables as text and problem files as JSON.  ``golden/reference``
holds the outputs of ``tests/data/reference/make_reference.sh`` written the
same way, against which ``tests/test_reference.py`` checks its run to 1e-12.
"""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

GOLDEN = os.path.join(os.path.dirname(__file__), "data", "golden")
INPUTS = ("make_golden.sh", "fibres.csv", "fibres3d.csv", "cantilever.json")
#: relative tolerance of every array (of its largest entry): the same machine
TOL = 1e-12
#: what records when, how long or with what a file was written, not what it holds
VOLATILE = {"created", "updated", "femnet_version", "femnet_version_last", "checksum", "seconds"}
#: rounding measures, not results: compared as both below these (absolute)
ROUNDING = {"residual": 1e-10, "path_residual": 1e-8, "path_energy_increment": 1e-12,
            "path_residual_floor": 1e-8}
#: rounding measures compared within a factor of ten (Newton's floor of the residual)
FLOORS = {"residual_floor"}
#: (file prefix, dataset): columns that are rounding measures (below 1e-8) and one time
#: (:data:`femnet.active.study.SCALARS`: virial and Betti errors, seconds)
COLUMNS = {("active", "scalars"): (slice(3, 5), slice(5, 6))}
#: keys added to a file since the golden run (the rest compared as before): the shear
#: npz's datasets under its HDF5 twin's names (``seeds`` is kept; issue 31), why an
#: active run's nonlinear paths ended (``path_end``; issue 33)
ADDED = {"shear.npz": {"seed", "shifted", "residual_floor"}, "active.h5": {"path_end"},
         "active_box.h5": {"path_end"}}


@pytest.fixture(scope="module")
def rerun(tmp_path_factory):
    out = tmp_path_factory.mktemp("golden")
    for name in INPUTS:
        shutil.copy(os.path.join(GOLDEN, name), out)
    bindir = os.path.dirname(sys.executable)
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""))
    r = subprocess.run(["sh", "make_golden.sh"], cwd=out, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def outputs(*suffixes):
    return sorted(f for f in os.listdir(GOLDEN) if f.endswith(suffixes) and f not in INPUTS)


def close(a, b, what):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, what
    if a.dtype.kind in "fc":
        assert np.array_equal(np.isnan(a), np.isnan(b)), what
        a, b = a[~np.isnan(b)], b[~np.isnan(b)]
        scale = max(float(np.max(np.abs(b), initial=0.0)), 1e-300)
        assert np.max(np.abs(a - b), initial=0.0) <= TOL * scale, what
    else:
        assert np.array_equal(a, b), what


def compare_npz(new_path, old_path, name):
    with np.load(old_path, allow_pickle=False) as old, np.load(new_path, allow_pickle=False) as new:
        assert set(new.files) == set(old.files) | ADDED.get(name, set()), name
        for k in old.files:
            if k in VOLATILE:
                continue
            if k in FLOORS:
                assert np.all(np.abs(np.log10(new[k] / old[k])) <= 1), f"{name}: {k}"
            elif k in ROUNDING:
                assert np.all(np.abs(new[k]) <= ROUNDING[k]) and np.all(np.abs(old[k]) <= ROUNDING[k])
            elif k == "source":
                assert json.loads(str(new[k])) == json.loads(str(old[k])), f"{name}: {k}"
            else:
                close(new[k], old[k], f"{name}: {k}")


def compare_h5(new_path, old_path, name):
    h5py = pytest.importorskip("h5py")
    with h5py.File(old_path, "r") as old, h5py.File(new_path, "r") as new:
        keep = {k for k in old.attrs if k not in VOLATILE}
        assert keep == {k for k in new.attrs if k not in VOLATILE}
        for k in keep:
            close(np.asarray(new.attrs[k]), np.asarray(old.attrs[k]), f"{name} attr {k}")
        names, new_names = [], []
        old.visit(lambda n: names.append(n) if isinstance(old[n], h5py.Dataset) else None)
        new.visit(lambda n: new_names.append(n) if isinstance(new[n], h5py.Dataset) else None)
        assert sorted(set(names) | ADDED.get(name, set())) == sorted(new_names) and names
        for n in names:
            a, b, leaf = new[n][()], old[n][()], n.rpartition("/")[2]
            if leaf in VOLATILE:
                continue
            if leaf in FLOORS:
                assert np.all(np.abs(np.log10(a / b)) <= 1), f"{name}: {n}"
                continue
            cols = next((c for (pre, d), c in COLUMNS.items() if name.startswith(pre) and n == d), None)
            if cols is not None:
                rounding, volatile = cols
                assert np.all(np.abs(a[..., rounding]) <= 1e-8) and np.all(np.abs(b[..., rounding]) <= 1e-8)
                keep = np.ones(a.shape[-1], bool)
                keep[rounding] = keep[volatile] = False
                a, b = a[..., keep], b[..., keep]
            close(a, b, f"{name}: {n}")


def compare_vtu(new_path, old_path, name):
    meshio = pytest.importorskip("meshio")
    old, new = meshio.read(old_path), meshio.read(new_path)
    close(new.points, old.points, "points")
    assert set(new.point_data) == set(old.point_data) and set(new.cell_data) == set(old.cell_data)
    for k in old.point_data:
        close(new.point_data[k], old.point_data[k], f"{name}: {k}")
    for k in old.cell_data:
        for a, b in zip(new.cell_data[k], old.cell_data[k]):
            close(a, b, f"{name}: {k}")


def compare_table(new_path, old_path, name):
    assert open(new_path).read().splitlines() == open(old_path).read().splitlines(), name


def compare_json(new_path, old_path, name):
    old, new = (json.load(open(p)) for p in (old_path, new_path))
    for d in (old, new):
        d.get("metadata", {}).pop("femnet_version", None)
    assert new == old, name


COMPARE = {".npz": compare_npz, ".h5": compare_h5, ".vtu": compare_vtu, ".csv": compare_table,
           ".txt": compare_table, ".json": compare_json}


def compare_file(new_path, old_path):
    """Assert the file ``new_path`` holds what ``old_path`` holds (to :data:`TOL`)."""
    name = os.path.basename(old_path)
    COMPARE[os.path.splitext(name)[1]](new_path, old_path, name)


def test_golden_outputs_exist():
    assert len(outputs(".npz")) >= 8 and len(outputs(".h5")) >= 5 and len(outputs(".vtu")) == 2


@pytest.mark.parametrize("name", outputs(*COMPARE))
def test_outputs_match(rerun, name):
    compare_file(rerun / name, os.path.join(GOLDEN, name))
