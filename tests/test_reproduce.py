"""The reproduction script runs end to end at a tiny scale (the real run is in docs/reproduction.md)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")
ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_reproduce_tiny(tmp_path):
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "07_reproduce_paper.py"), "--scale", "0.0003",
         "--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "figs"), "--workers", "1",
         "--only", "fig04", "fig09", "fig14", "fig20"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    figs = {p.name for p in (tmp_path / "figs").iterdir()}
    assert {"fig04_g_f_2.png", "fig09_g_r_0_R3_lambda.png", "fig14_sfrac_perp_sizes.png",
            "fig20_decay_length_vs_R.png"} <= figs
    summary = json.loads((tmp_path / "figs" / "summary.json").read_text())
    assert summary["runs"]["R1_Lc29.1_lam0.191"]["n_ok"] >= 2
