"""The scorer's streaming pass on recorded runs scores them as its record-based path does, to the bit.

Record-based reference: read_series of the scored columns, then score_signals (score_bag's path for runs the
streaming pass does not take). Compared as the JSON the scorer prints.
"""
from __future__ import annotations

import json

import pytest

from hdd_tools.analysis import scorer
from hdd_tools.bag import open_bag, read_series
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.composed import run_composed

CS, PS = "/hdd/controller_state", "/hdd/plant_state"


def _record_based(bag_path, pes=False):
    bag = open_bag(bag_path)
    series = read_series(bag, [CS, PS], {CS: scorer.SCORED_CONTROLLER_FIELDS, PS: scorer.SCORED_PLANT_FIELDS})
    cs, ps = series[CS], series[PS]
    info = scorer.run_info(bag)
    info.setdefault("controller_type", str(cs["controller_type"][0]))
    out = {"bag": str(bag.path), "truncated": bag.truncated}
    out.update(scorer.score_signals(cs["t"], cs["e1"], cs["u"], cs["y"], cs["qd"], info, ps["q"], ps["w_out"]))
    if pes:
        out["pes"] = scorer.pes_of_run(cs["y"], cs["qd"], float(info["plant.sample_time"]))
    return out


@pytest.mark.graph
@pytest.mark.parametrize("scenario, controller, pes", [("step", "rise_nn", False), ("disturbance", "rise_nn", False),
                                                       ("benchmark", None, True)])
def test_recorded_run_streamed_scores_equal_record_based(ros_domain, tmp_path, monkeypatch, scenario, controller, pes):
    streamed = []
    original = scorer.stream_run_metrics
    monkeypatch.setattr(scorer, "stream_run_metrics", lambda *a, **k: streamed.append(1) or original(*a, **k))
    cfg = build_run_config(scenario, controller, overrides=["num_samples:=1200"])
    run = run_composed(cfg, tmp_path / "run", record=True, timeout=120)
    bag = open_bag(run.bag)
    assert bag.counts_source == "summary"
    scores = scorer.score_bag(bag, pes=pes)
    assert streamed == [1] and scores["samples"] == 1200
    assert json.dumps(scorer._json_safe(scores)) == json.dumps(scorer._json_safe(_record_based(run.bag, pes)))
