"""The committed docs/results/scores.json is what the current code produces: the main job's runs, re-run in composed
mode (the same nodes in one process, bit for bit the node graph's numbers), give the recorded scores. A change to
the code that changes a result fails here until the results are regenerated at a clean HEAD
(`bash bringup_scripts/run_paper_study.sh`, then copy output/study/{report.md,scores.json,figures} to docs/results)."""
from __future__ import annotations

import json
import math
from pathlib import Path

from hdd_tools.experiments.study import run_study, study_configs

RECORDED = Path(__file__).resolve().parents[2] / "docs" / "results" / "scores.json"


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-15)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def test_recorded_scores_are_what_the_code_produces(ros_domain, tmp_path):
    recorded = {s["run"]: s for s in json.loads(RECORDED.read_text())}
    runs = study_configs()
    assert sorted(r.name for r in runs) == sorted(recorded), (
        "docs/results/scores.json does not hold the study's runs: regenerate it")
    scores = run_study(tmp_path / "study", composed=True, progress=lambda _line: None, runs=runs)
    for s in scores:
        want = recorded[s["run"]]
        assert sorted(k for k in s if k != "bag") == sorted(k for k in want if k != "bag"), s["run"]
        for key, value in want.items():
            if key == "bag":
                continue
            assert _same(s[key], value), (s["run"], key, s[key], value)
