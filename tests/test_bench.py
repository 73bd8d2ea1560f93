"""`femnet bench` runs and reports what it measured (no timing is asserted)."""

import json

import numpy as np

from femnet.cli import main


def test_bench_pipeline_and_midpoints_json(capsys):
    assert main(["bench", "pipeline", "midpoints", "-n", "2", "--R", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    stages = {r["stage"] for r in out["pipeline"]}
    assert {"generate", "prune", "assemble", "factor", "solve", "energy", "accumulate",
            "total"} <= stages
    total = next(r["median_ms"] for r in out["pipeline"] if r["stage"] == "total")
    assert total > 0
    diff = {r["model"]: r["max_rel_difference"] for r in out["midpoints"]}
    assert diff["explicit midpoints"] < 1e-9


def test_bench_threshold_table(capsys):
    assert main(["bench", "threshold", "-n", "1", "--R", "0.5"]) == 0
    text = capsys.readouterr().out
    assert "## threshold" in text and "| min_segment/l_c |" in text


def test_bench_unknown_case_is_a_one_line_error(capsys):
    assert main(["bench", "nonsense"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("femnet: error:")


def test_bench_nonlinear_rows_are_errors_against_the_reference():
    from femnet.bench.nonlinear import QUANTITIES, nonlinear
    rows = nonlinear(L_over_lc=10.0, box=2.1, steps=3, counts=(1, "auto"), reference=2)
    assert [r["segment_elements"] for r in rows] == ["1", "auto", "2"]
    ref = rows[-1]
    assert all(ref[f"err_{k}_pct"] == 0 for k in QUANTITIES) and ref["n_dof"] > rows[0]["n_dof"]
    assert rows[0]["cpu_vs_1"] == 1.0
    assert all(0 <= r["checks_pct"] <= 100 for r in rows)


def test_bench_nonlinear_study_rows_and_median():
    """The speed study on one small point: both curves' sizes and times, their ratio, the
    share of the stability checks, and a median row."""
    from femnet.bench.nonlinear import study
    rows = study(points=((10.0, 0.191, 2.1), (10.0, 0.089, 2.1)), steps=3)
    assert [r["L_over_lc"] for r in rows] == [10.0, 10.0, "median"]
    for r in rows[:2]:
        assert r["dofs_auto"] >= r["dofs_1"] and r["auto_vs_1"] == r["cpu_auto_s"] / r["cpu_1_s"]
        assert 0 <= r["checks_pct"] <= 100 and r["newton_auto"] > 0
    assert rows[-1]["auto_vs_1"] == np.median([r["auto_vs_1"] for r in rows[:2]])
