"""The Sphinx documentation builds with warnings as errors (skipped without Sphinx)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_sphinx_build_without_warnings(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    pytest.importorskip("myst_parser")
    out = tmp_path / "html"
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q",
                        str(ROOT / "docs"), str(out)], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    # the API reference is rendered from the docstrings of every package ...
    api = {p.stem: p.read_text() for p in (out / "api").glob("*.html")}
    for pkg in ("network", "frame", "solvers", "analysis", "ensemble", "bulk", "continuum",
                "io", "plot", "cli"):
        assert f"femnet.{pkg}" in api[pkg], pkg
    assert "make_disc_network" in api["network"] and "Parameters" in api["network"]
    assert "check_memory" in api["index"]
    # ... and the tutorials are pages of it, linked from the index
    index = (out / "index.html").read_text()
    for page in ("getting-started", "ensemble", "bulk", "continuum", "performance",
                 "reproduction"):
        assert (out / f"{page}.html").exists() and f'href="{page}.html"' in index, page
    assert (out / "_images" / "demo.png").exists()
