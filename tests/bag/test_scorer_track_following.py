"""The scorer on a track-following run (the HDD benchmark plant) and on a step: which metrics, which unit of u.

Synthetic series (no bag): a head held at its track with a small residual error, the reference a step to where the
head starts (the benchmark's track following), and the same head stepping 1 um. Oracles: the definitions (no step:
no settling time, no overshoot; the benchmark's command is a current [A], the VCM's a voltage [V]) and numpy for
PES 3 sigma.
"""
from __future__ import annotations

import numpy as np

from hdd_tools.analysis.scorer import score_signals, to_markdown

T = np.arange(2000) * 3.8e-5
ERROR = 1e-9 * np.sin(2 * np.pi * 120 * T)


def _track_following() -> dict:
    info = {"plant.plant_model": "hdd_benchmark", "controller_type": "benchmark_baseline", "scenario": "benchmark",
            "controller.reference.type": "step", "controller.reference.target": "0.0"}
    q = np.zeros_like(T)
    return score_signals(T, -ERROR, 1e-3 * np.cos(T), ERROR, np.zeros_like(T), info, q=q, w_out=ERROR)


def test_track_following_has_no_step_metrics_and_scores_u_in_amperes() -> None:
    score = _track_following()
    for key in ("settling_ms", "settling_5pct_ms", "settling_2pct_ms", "overshoot_pct"):
        assert key not in score
    assert score["command_unit"] == "A"
    assert np.isclose(score["pes_3sigma_um"], 3 * np.std(-ERROR) * 1e6)  # from t_step = 0: the whole run
    text = to_markdown([{**score, "bag": "runs/benchmark/bag"}])
    assert "| max abs u [A] |" in text and "settling" not in text and "overshoot" not in text


def test_a_step_keeps_its_step_metrics_in_volts() -> None:
    info = {"plant.plant_model": "lugre_vcm", "controller_type": "pd", "scenario": "step",
            "controller.reference.type": "step", "controller.reference.target": "1e-06"}
    head = 1e-6 * (1 - np.exp(-T / 1e-3))
    score = score_signals(T, 1e-6 - head, np.ones_like(T), head, np.full_like(T, 1e-6), info, q=head,
                          w_out=np.zeros_like(T))
    assert score["command_unit"] == "V" and np.isfinite(score["settling_5pct_ms"]) and "overshoot_pct" in score
    both = to_markdown([{**score, "bag": "a/bag"}, {**_track_following(), "bag": "b/bag"}])
    assert "| max abs u [A/V] |" in both and "| settling time 5 % [ms] |" in both
