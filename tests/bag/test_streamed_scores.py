"""score_bag's streaming pass against the record-based scores (every column read whole, then score_signals).

The reference here is the scorer's record-based implementation: read_series of the scored columns, then
score_signals, as score_bag computes them for runs the streaming pass does not take. Scores are compared as the
JSON the CLI prints, so every bit of every float must agree.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from hdd_tools.analysis import scorer
from hdd_tools.analysis.scorer import score_bag, score_signals
from hdd_tools.analysis.streamed_scores import BandEntry, Peak
from hdd_tools.analysis import metrics
from hdd_tools.bag import open_bag, read_series

CS, PS = "/hdd/controller_state", "/hdd/plant_state"
STEP = {"scenario": "step", "controller_type": "rise_nn", "controller.reference.type": "step",
        "controller.reference.target": "1e-06", "controller.reference.amplitude": "2e-06"}


def _record_based(bag_dir: Path, band: float = 0.05, energy_window: tuple[float, float] | None = None) -> dict[str, Any]:
    bag = open_bag(bag_dir)
    series = read_series(bag, [CS, PS], {CS: scorer.SCORED_CONTROLLER_FIELDS, PS: scorer.SCORED_PLANT_FIELDS})
    cs, ps = series[CS], series[PS]
    info = scorer.run_info(bag)
    info.setdefault("controller_type", str(cs["controller_type"][0]))
    out: dict[str, Any] = {"bag": str(bag.path), "truncated": bag.truncated}
    out.update(score_signals(cs["t"], cs["e1"], cs["u"], cs["y"], cs["qd"], info, ps["q"], ps["w_out"], band,
                             energy_window))
    return out


def _json(scores: dict[str, Any]) -> str:
    return json.dumps(scorer._json_safe(scores), indent=1)


CASES = {
    "step": dict(custom=STEP),
    "step later, small chunks": dict(custom={**STEP, "controller.reference.step_time": "0.0123"}, chunk_size=1500),
    "sine": dict(custom={**STEP, "controller.reference.type": "sine", "controller.reference.frequency": "100.0"}),
    "disturbed": dict(custom={**STEP, "plant.output_disturbance.amplitude": "2e-7",
                              "plant.output_disturbance.time": "0.02"}),
    "disturbed, ringing": dict(custom={**STEP, "plant.output_disturbance.amplitude": "2e-7",
                                       "plant.output_disturbance.time": "0.01"}, wn=800.0, zeta=0.05),
    "track following": dict(custom={**STEP, "controller.reference.target": "0.0"}, target=0.0),
    "never settles": dict(custom=STEP, wn=300.0, zeta=0.05),
    "step after the run": dict(custom={**STEP, "controller.reference.step_time": "5.0"}),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("window", [None, (0.004, 0.03)])
def test_streamed_scores_equal_the_record_based_ones(tmp_path: Path, synth: SimpleNamespace, case: str,
                                                     window: tuple[float, float] | None) -> None:
    bag_dir = tmp_path / "run"
    synth.write_run(bag_dir, n=500, **CASES[case])
    streamed = score_bag(bag_dir, 0.03, window)
    assert streamed.keys() == _record_based(bag_dir, 0.03, window).keys()
    assert _json(streamed) == _json(_record_based(bag_dir, 0.03, window))


def test_streaming_pass_is_taken_and_left(tmp_path: Path, synth: SimpleNamespace,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """The run-info keys decide the path; a run without them is scored from its records (same scores)."""
    taken = []
    original = scorer.stream_run_metrics
    monkeypatch.setattr(scorer, "stream_run_metrics", lambda *a, **k: taken.append(1) or original(*a, **k))
    with_info, without = tmp_path / "with", tmp_path / "without"
    synth.write_run(with_info, n=300, custom=STEP)
    synth.write_run(without, n=300, custom={"scenario": "step", "controller_type": "rise_nn"})
    score_bag(with_info)
    assert taken == [1]
    assert _json(score_bag(without)) == _json(_record_based(without))
    assert taken == [1]


def test_band_entry_and_peak_keep_the_deciding_samples() -> None:
    """Chunk by chunk, against metrics.band_entry_time and max_abs over the whole signal (hand-made signal: the
    last sample outside 0.5 is index 6, so the band is entered at t[7])."""
    t = np.arange(10) * 0.1
    err = np.array([0.0, 2.0, -1.0, 0.1, 0.7, np.nan, -0.6, 0.2, 0.1, 0.0])
    test, peak = BandEntry(0.15, 0.5), Peak()
    for lo, hi in ((0, 3), (3, 7), (7, 10)):
        test.feed(lo, t[lo:hi], err[lo:hi])
        peak.feed(err[lo:hi], np.abs(err[lo:hi]))
    assert test.time(t) == metrics.band_entry_time(t, err, 0.5, 0.15) == t[7] - 0.15
    assert metrics.max_abs(peak.array()) == metrics.max_abs(err) == 2.0


@pytest.mark.parametrize("case", ["step", "track following"])
def test_streamed_pes_equals_the_record_based_one(tmp_path: Path, synth: SimpleNamespace, case: str) -> None:
    bag_dir = tmp_path / "run"
    synth.write_run(bag_dir, n=1500, **CASES[case])
    streamed = score_bag(bag_dir, pes=True, track_pitch=1e-7, sectors_per_revolution=100)
    bag = open_bag(bag_dir)
    cs = read_series(bag, [CS], {CS: scorer.SCORED_CONTROLLER_FIELDS})[CS]
    expected = {**_record_based(bag_dir), "pes": scorer.pes_of_run(cs["y"], cs["qd"], float(cs["t"][1] - cs["t"][0]),
                                                                   1e-7, 100)}
    assert streamed["pes"]["revolutions"] >= 10
    assert _json(streamed) == _json(expected)
