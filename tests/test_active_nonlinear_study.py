"""femnet active beyond the linear regime: one nonlinear path per load and sign through the
force levels, its file (format 2, resumable, format 1 files still read), table and
figures."""

import json
import os

import numpy as np
import pytest

from femnet.active.store import COLUMNS, ActiveStore
from femnet.active.study import SCALARS, VALUE_FIELDS
from femnet.analysis.active import MEASURES
from femnet.cli import main
from femnet.io.hdf5 import CHECKSUM

BASE = ["active", "--L-over-lc", "15", "--lambda-over-L", "0.191", "--R", "0.6", "--seed", "3", "-q",
        "--kinds", "bond"]
LEVELS = ["0.1", "3", "30"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("nl")
    nl, lin = str(d / "nl.h5"), str(d / "lin.h5")
    assert main(BASE + ["-n", "3", "-o", nl, "--workers", "1", "--forces", *LEVELS]) == 0
    assert main(BASE + ["-n", "3", "-o", lin, "--workers", "1", "--forces", "1e-4"]) == 0
    return nl, lin, d


def test_levels_follow_the_nonlinear_path(runs):
    nl, lin, _ = runs
    s, l = ActiveStore.load(nl), ActiveStore.load(lin)
    assert s.params["solve"] == "nonlinear" and l.params["solve"] == "linear" and s.n_ok == 3
    a, b = s.arrays(), l.arrays()
    done = a["levels_done"]
    assert np.all(done >= 2) and np.any(done == 3)
    v = a["values"]
    A = v[..., MEASURES.index("A")]
    # reached levels are measured, the others NaN
    for i, k, sg in np.ndindex(done.shape):
        assert np.all(np.isfinite(A[i, k, sg, :done[i, k, sg]])) and np.all(np.isnan(A[i, k, sg, done[i, k, sg]:]))
    # at 0.1 kappa / l_c^2 the path is the linear response: both signs, the linear run's A
    A_lin = b["values"][:, :, 0, 0, MEASURES.index("A")]
    np.testing.assert_allclose(A[:, :, 0, 0], A_lin, rtol=1e-2, atol=1e-3)
    np.testing.assert_allclose(A[:, :, 1, 0], A_lin, rtol=1e-2, atol=1e-3)
    # beyond the bond's buckling the signs part: the extensile pair is no longer the mirror
    top = done[:, 0, 0] == 3
    assert np.all(np.abs(A[top, 0, 0, 2] - A[top, 0, 1, 2]) > 0.05 * np.abs(A[top, 0, 1, 2]))
    # the identities in the current configuration, and the counts
    assert np.all(a["scalars"][:, SCALARS.index("virial_error")] < 1e-9)
    nb = v[..., VALUE_FIELDS.index("n_buckled")]
    rad = a["radial"].sum(axis=-1)
    reached = np.isfinite(nb)
    np.testing.assert_array_equal(rad[reached], nb[reached])
    assert np.all(a["shells"].sum(axis=-1) <= a["scalars"][:, None, SCALARS.index("n_segments")])
    assert np.nanmax(v[..., VALUE_FIELDS.index("n_over_euler")]) >= 1       # beyond buckling
    # the table counts the networks at each level
    t = s.summary()
    row = t[(t[:, 0] == 0) & (t[:, 1] == 0) & (t[:, 2] == 30)][0]
    assert row[COLUMNS.index("n")] == np.sum(done[:, 0, 0] == 3)
    assert np.isclose(row[COLUMNS.index("A")], np.nanmean(A[:, 0, 0, 2]), rtol=1e-12)


def test_resume_and_extension_give_the_same_bits(runs, tmp_path):
    nl, _, _ = runs
    path = str(tmp_path / "x.h5")
    assert main(BASE + ["-n", "1", "-o", path, "--workers", "1", "--forces", *LEVELS]) == 0
    assert main(BASE + ["-n", "3", "-o", path, "--workers", "2", "--block", "1", "--forces", *LEVELS]) == 0
    x, y = ActiveStore.load(path).arrays(), ActiveStore.load(nl).arrays()
    keep = [k for k, name in enumerate(SCALARS) if name != "seconds"]
    for key in ("values", "radial", "shells", "levels_done", "placement"):
        assert np.array_equal(x[key], y[key], equal_nan=True), key
    assert np.array_equal(x["scalars"][:, keep], y["scalars"][:, keep], equal_nan=True)
    assert main(BASE + ["-n", "3", "-o", path, "--forces", *LEVELS, "--error-tol", "1e-4"]) == 2


def test_modes_and_plot_read_it(runs, capsys):
    nl, lin, d = runs
    assert main(["modes", nl, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["parameters"]["levels"] == [0.1, 3.0, 30.0] and len(out["rows"]) == 3 * 2
    assert {"A_ref", "n_buckled", "error_max"} <= set(out["columns"])
    pytest.importorskip("matplotlib")
    assert main(["plot", nl, lin, "-o", str(d / "figs")]) == 0
    names = sorted(os.listdir(d / "figs"))
    assert names == ["active_A_by_kind.png", "active_A_histograms.png", "active_A_of_F.png",
                     "active_buckled_shells.png"]


def test_format_1_files_still_read(runs, tmp_path):
    """A linear run's file as femnet wrote it before the nonlinear path (13 measures, no
    radial datasets): it reads, A_ref = A, every level done, and resumes into format 2."""
    import shutil

    import h5py
    _, lin, _ = runs
    old = str(tmp_path / "old.h5")
    shutil.copy(lin, old)
    with h5py.File(old, "r+") as f:
        v = f["values"][..., :len(MEASURES)]
        del f["values"], f["radial"], f["shells"], f["levels_done"]
        f.create_dataset("values", data=v).attrs["fields"] = json.dumps(MEASURES)
        p = json.loads(f.attrs["parameters"])
        for k in ("solve", "path", "error_tol", "segment_elements", "bow", "radial_bins"):
            p.pop(k)
        f.attrs["parameters"] = json.dumps(p)
        f.attrs["format_version"] = 1
        del f.attrs[CHECKSUM]                   # (files of format 1 had their own; this one is new)
    s, ref = ActiveStore.load(old), ActiveStore.load(lin)
    a, b = s.arrays(), ref.arrays()
    np.testing.assert_array_equal(a["values"][..., :len(MEASURES)], b["values"][..., :len(MEASURES)])
    np.testing.assert_array_equal(a["values"][..., VALUE_FIELDS.index("A_ref")],
                                  b["values"][..., MEASURES.index("A")])
    assert np.all(a["levels_done"] == 1) and s.params["solve"] == "linear"
    assert main(BASE + ["-n", "4", "-o", old, "--workers", "1", "--forces", "1e-4"]) == 0
    with h5py.File(old, "r") as f:
        assert f.attrs["format_version"] == 2 and f["radial"].shape[0] == 4


@pytest.mark.slow
def test_example_15_tiny(tmp_path):
    import subprocess
    import sys
    pytest.importorskip("matplotlib")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = tmp_path / "figs"
    res = subprocess.run([sys.executable, os.path.join(root, "examples", "15_active_nonlinear.py"), "-n", "1",
                          "--L-over-lc", "15", "--R", "0.6", "--runs", str(tmp_path / "runs"), "--out", str(out),
                          "--workers", "1"], check=True, env=dict(os.environ, PYTHONPATH=root),
                         capture_output=True, text=True)
    assert sorted(os.listdir(out)) == ["active_A_of_F.png", "active_buckled_shells.png", "active_nonlinear.csv",
                                       "active_nonlinear_summary.json"]
    assert "| 0.191 | contractile | 0.01 | 1 |" in res.stdout
    s = json.load(open(out / "active_nonlinear_summary.json"))
    assert set(s) == {"0.089", "0.191", "0.412"} and "onset" in s["0.191"]["contractile"]


@pytest.mark.slow
def test_coarse_levels_reach_as_far_as_fine_ones():
    """An extensile bond pair (L/l_c 12, R = 0.6 L, lambda/L 0.191, network 0 of seed 1) in
    five levels to 1000 kappa / l_c^2: the refinement at a level changes the model by
    much at once, and where its re-convergence fails the level is solved again from its
    start in substeps; before, this path ended at 100 (in 21 levels it reaches 1000).
    The far field is rectified there (A < 0, against the linear A = 0.08)."""
    from femnet.active.study import active_result, make_active_params
    p = make_active_params(12, 1, R=0.6, lam=0.191, kinds=["bond"], levels=[0.01, 1, 10, 100, 1000])
    r = active_result(p, 0)
    A = r["values"][0, 1, :, VALUE_FIELDS.index("A")]
    assert r["levels_done"][0, 1] == 5 and A[-1] < 0 < A[0]


def test_a_path_that_ends_early_says_why(runs, tmp_path, capsys):
    """``path_end`` holds the reason exactly where a path stopped below the top level;
    ``femnet modes`` counts them by reason; a format 2 file written before the dataset
    reads with every reason empty."""
    import h5py
    nl, _, _ = runs
    s = ActiveStore.load(nl)
    a = s.arrays()
    ok = np.array([x == "ok" for x in a["status"]])
    done, end = a["levels_done"][ok], a["path_end"][ok]
    assert np.array_equal(end == "", done == len(LEVELS))
    assert main(["modes", nl]) == 0
    text = capsys.readouterr().out
    assert ("paths that ended before" in text) == bool(np.any(done < len(LEVELS)))
    old = str(tmp_path / "old.h5")
    with open(nl, "rb") as src, open(old, "wb") as dst:
        dst.write(src.read())
    with h5py.File(old, "a") as f:
        del f["path_end"]
        del f.attrs[CHECKSUM]
    assert np.all(ActiveStore.load(old).arrays()["path_end"] == "")
