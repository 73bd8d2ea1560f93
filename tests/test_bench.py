"""`femnet bench` runs and reports what it measured (no timing is asserted)."""

import json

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
