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
