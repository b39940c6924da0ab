"""The main job's scores, re-run in composed mode, equal the committed docs/results/scores.json (recorded with the
multi-process graph by `bash bringup_scripts/run_paper_study.sh`): same numbers, whichever layout ran the nodes."""
from __future__ import annotations

import json
import math
from pathlib import Path

from hdd_tools.evaluation.study import run_study

RECORDED = Path(__file__).resolve().parents[2] / "docs" / "results" / "scores.json"


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-15)
    return a == b


def test_composed_study_reproduces_the_recorded_scores(ros_domain, tmp_path):
    recorded = {s["run"]: s for s in json.loads(RECORDED.read_text())}
    scores = run_study(tmp_path / "study", composed=True, progress=lambda _line: None)
    assert sorted(s["run"] for s in scores) == sorted(recorded)  # the 16 runs of the main job
    for s in scores:
        want = recorded[s["run"]]
        for key, value in want.items():
            if key == "bag":
                continue
            assert _same(s[key], value), (s["run"], key, s[key], value)
