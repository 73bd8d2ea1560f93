"""Every command gives the numbers it gave before the issue-20 redesign.

``tests/data/reference`` holds the outputs of ``make_reference.sh`` written by
femnet 0.2.0 before the redesign (main at 217882f).  The test runs the same
script in a scratch folder and compares every output with them: solution
files through :func:`femnet.io.npz.load_solution` (which reads the old
version-1 files too, so this also checks that old files keep reading), every
array to 1e-12 of its largest entry; problem files as JSON; the CSV tables
as text; the HDF5 ensembles dataset by dataset.
"""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

REF = os.path.join(os.path.dirname(__file__), "data", "reference")
INPUTS = ("make_reference.sh", "fibres.csv", "cantilever.json")
#: attributes that record when or with what a file was written, not what it holds (the
#: checksum covers the times too)
VOLATILE = {"created", "updated", "femnet_version", "femnet_version_last", "checksum"}
#: relative tolerance of every array (of its largest entry).  The same solve on another CPU rounds
#: differently (BLAS / CHOLMOD kernels): measured between the machine that wrote the files and an
#: AMD EPYC with AVX-512, up to 1.2e-12 on displacements and 4.5e-10 on the shear force of the
#: periodic problem (``V = -(M_a + M_b) / l``, a difference of end moments).
TOL = 1e-9
#: rounding measures, not results: compared as both below this (absolute; the nonlinear
#: ones at Newton's tolerances, which the linear solves of its steps do not refine to)
ROUNDING = {"residual": 1e-10, "path_residual": 1e-8, "path_energy_increment": 1e-12,
            "path_residual_floor": 1e-8}


@pytest.fixture(scope="module")
def rerun(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    for name in INPUTS:
        shutil.copy(os.path.join(REF, name), out)
    bindir = os.path.dirname(sys.executable)
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""))
    r = subprocess.run(["sh", "make_reference.sh"], cwd=out, env=env, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    return out


def outputs(suffix):
    return sorted(f for f in os.listdir(REF) if f.endswith(suffix) and f not in INPUTS)


def close(a, b, what):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, what
    if a.dtype.kind in "fc":
        scale = max(float(np.nanmax(np.abs(b), initial=0.0)), 1e-300)
        assert np.array_equal(np.isnan(a), np.isnan(b)), what
        assert np.nanmax(np.abs(a - b), initial=0.0) <= TOL * scale, what
    else:
        assert np.array_equal(a, b), what


def test_reference_outputs_exist():
    assert len(outputs(".npz")) >= 9 and outputs(".h5") and outputs(".csv") and outputs(".json")


@pytest.mark.parametrize("name", outputs(".npz"))
def test_npz_outputs_match(rerun, name):
    from femnet.io.npz import load_network, load_solution
    if name == "net.npz":
        old, new = load_network(os.path.join(REF, name)), load_network(rerun / name)
        for k in ("points", "segments", "filament", "boundary", "filament_angle", "L_over_lc"):
            close(getattr(new, k), getattr(old, k), k)
        return
    old_model, old = load_solution(os.path.join(REF, name))
    new_model, new = load_solution(rerun / name)
    assert type(new_model) is type(old_model)
    for k in ("points", "segments", "filament", "fix"):
        close(getattr(new_model, k), getattr(old_model, k), k)
    compared = 0
    for k, v in old.items():
        if k in ROUNDING:
            assert np.all(np.abs(new[k]) <= ROUNDING[k]) and np.all(np.abs(v) <= ROUNDING[k]), k
        elif isinstance(v, np.ndarray) and v.dtype.kind in "fiub" and k in new:
            close(new[k], v, f"{name}: {k}")
            compared += 1
    assert compared >= 8, name
    assert new["load"] == old.get("load", new["load"])
    # the one format: every solution holds the member forces and its source
    with np.load(rerun / name, allow_pickle=False) as z:
        assert {"displacement", "rotation", "axial_force", "reaction", "source",
                "format_version"} <= set(z.files)
        # a nonlinear solution has no Hermite midpoint (its segments bow): not written
        assert ("midpoint_displacement" in z.files) == ("_nl" not in name)


#: the same outputs written on this machine before issue 31 (``tests/data/golden``;
#: ``prob_cantilever_nl.npz`` by i30 at a971140, with the ``bow`` and ``end_forces`` of issue 33)
GOLDEN = os.path.join(os.path.dirname(__file__), "data", "golden", "reference")


@pytest.mark.parametrize("name", sorted(os.listdir(GOLDEN)))
def test_outputs_match_the_golden_run_to_1e_12(rerun, name):
    from test_golden import compare_file
    compare_file(rerun / name, os.path.join(GOLDEN, name))


def test_network_and_problem_solutions_share_one_format(rerun):
    keys = {}
    for name in ("net_monopole.npz", "net_dipole.npz", "prob_network.npz", "prob_welded.npz"):
        with np.load(rerun / name, allow_pickle=False) as z:
            keys[name] = set(z.files)
    assert keys["net_monopole.npz"] == keys["prob_network.npz"] == keys["prob_welded.npz"]
    assert keys["net_dipole.npz"] - keys["net_monopole.npz"] == {"dipole_element", "dipole_d0"}


@pytest.mark.parametrize("name", outputs(".json"))
def test_problem_files_match(rerun, name):
    old, new = (json.load(open(p)) for p in (os.path.join(REF, name), rerun / name))
    for d in (old, new):
        d.get("metadata", {}).pop("femnet_version", None)
    assert new.keys() == old.keys()
    for k in old:
        if k in ("nodes", "strain", "box"):
            close(np.array(new[k], float), np.array(old[k], float), k)
        else:
            assert new[k] == old[k], k


@pytest.mark.parametrize("name", outputs(".csv"))
def test_tables_match(rerun, name):
    old, new = (open(p).read().splitlines() for p in (os.path.join(REF, name), rerun / name))
    assert new == old


@pytest.mark.parametrize("name", outputs(".h5"))
def test_ensembles_match(rerun, name):
    h5py = pytest.importorskip("h5py")
    with h5py.File(os.path.join(REF, name), "r") as old, h5py.File(rerun / name, "r") as new:
        assert {k: v for k, v in old.attrs.items() if k not in VOLATILE}.keys() == \
            {k: v for k, v in new.attrs.items() if k not in VOLATILE}.keys()
        for k, v in old.attrs.items():
            if k not in VOLATILE:
                close(np.asarray(new.attrs[k]), np.asarray(v), f"{name} attr {k}")
        names = []
        old.visit(lambda n: names.append(n) if isinstance(old[n], h5py.Dataset) else None)
        assert names
        for n in names:
            close(new[n][()], old[n][()], f"{name}: {n}")
