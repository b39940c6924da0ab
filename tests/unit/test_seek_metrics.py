"""Seek metrics (hdd_tools.analysis.seek_metrics) on synthetic signals, against values worked out by hand."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hdd_tools.analysis.seek_metrics import run_seeks, seek_metrics, seek_starts, seeks_markdown

TE = 0.5e-3  # s
PITCH = 1.0  # positions in tracks: the bands are 0.10 and 0.15
# A 10-track seek: two seek samples, two settle samples, then the follower (law "rise_nn").
Y = [0.0, 3.0, 7.0, 10.5, 10.12, 9.87, 10.05, 10.0, 10.0, 10.02, 9.98]
MODE = ["seek", "seek", "settle", "settle"] + ["rise_nn"] * 7
U = [3.0, 3.0, -3.0, -2.0, -1.0, 0.5, 0.2, 0.1, 9.0, 9.0, 9.0]  # 9 V after settling: outside the seek window


def test_a_seek_that_settles_matches_the_hand_worked_values():
    # e = 10 - y: 10, 7, 3, -0.5, -0.12, 0.13, -0.05, 0, 0, -0.02, 0.02. Outside 0.10: samples 0-5; outside 0.15:
    # 0-3. Switch at 4. Dwell 2: inside from 6, 7 - 5 = 2 -> settled at sample 7 (window 0..7).
    m = seek_metrics(TE, np.array(Y), np.array(U), MODE, 10.0, PITCH, dwell=2, start_sample=100)
    assert m.settled and m.start_sample == 100 and m.switch_sample == 104
    assert m.seek_time == pytest.approx(6 * TE)  # first sample after the last one outside 10 %: 6
    assert m.seek_time_read == pytest.approx(4 * TE)
    assert m.settle_time == pytest.approx(2 * TE)  # samples 4, 5 outside after the switch
    assert m.overshoot_tracks == pytest.approx(0.5)  # y = 10.5
    assert m.length_tracks == pytest.approx(10.0)
    assert m.peak_command == 3.0  # the 9 V samples come after the settled sample
    assert m.rms_command == pytest.approx(math.sqrt((9 + 9 + 9 + 4 + 1 + 0.25 + 0.04 + 0.01) / 8))
    # Residual: samples 8-10, e = 0, -0.02, 0.02.
    assert m.residual_samples == 3
    assert m.residual_rms_tracks == pytest.approx(math.sqrt(0.0008 / 3))
    assert m.residual_peak_tracks == pytest.approx(0.02)
    assert m.residual_3sigma_tracks == pytest.approx(3 * math.sqrt(0.0008 / 3))


def test_the_dwell_decides_where_the_seek_ends():
    # Dwell 5 is never reached (only samples 6-10 are inside, 10 - 5 = 5 -> settled at the last sample, no residual).
    m = seek_metrics(TE, np.array(Y), np.array(U), MODE, 10.0, PITCH, dwell=5)
    assert m.settled and m.residual_samples == 0 and math.isnan(m.residual_rms_tracks)
    assert m.peak_command == 9.0
    assert not seek_metrics(TE, np.array(Y), np.array(U), MODE, 10.0, PITCH, dwell=6).settled


def test_a_seek_downwards_and_one_that_never_switches():
    y = -np.array(Y)  # the same seek towards -10: overshoot is travel below -10
    m = seek_metrics(TE, y, np.array(U), MODE, -10.0, PITCH, dwell=2)
    assert m.overshoot_tracks == pytest.approx(0.5) and m.seek_time == pytest.approx(6 * TE)
    never = seek_metrics(TE, np.array(Y[:4]), np.array(U[:4]), MODE[:4], 10.0, PITCH)
    assert not never.settled and never.switch_sample == -1 and math.isnan(never.settle_time)
    assert never.seek_time == pytest.approx(4 * TE)  # still outside at its last sample


def test_seeks_are_found_where_the_target_changes_or_a_seek_mode_begins():
    hold = ["pd"] * 3
    mode = np.array(hold + MODE + MODE[:2] + ["seek"] * 2 + ["pd"] * 2)
    qd = np.array([0.0] * 3 + [10.0] * len(MODE) + [10.0] * 2 + [-5.0] * 4)
    # seek mode begins at 3; the second seek begins at 14 (seek after follow, same target: a re-seek); at 16 the
    # target changes inside a seek (a preemption).
    assert seek_starts(mode, qd) == [3, 14, 16]
    # A run without any seek sample has no seeks (a reference step is not one) unless the action says so.
    assert seek_starts(np.array(["pd"] * 4), np.array([0.0, 0.0, 1.0, 1.0])) == []
    assert seek_starts(np.array(["pd"] * 4), np.array([0.0, 0.0, 1.0, 1.0]), seeks_known=True) == [2]
    y = np.concatenate([[0.0] * 3, Y, [10.0, 10.0], [8.0, 2.0, -5.0, -5.0]])
    seeks = run_seeks(TE, y, np.ones_like(y), mode, qd, PITCH, dwell=2, first_sample=1000)
    assert [s.start_sample for s in seeks] == [1003, 1014, 1016]
    assert seeks[0].seek_time == pytest.approx(6 * TE) and seeks[0].residual_samples == 3
    assert seeks[2].target_position == -5.0 and seeks[2].switch_sample == 1018
    table = seeks_markdown([s.as_dict() for s in seeks])
    assert table.count("\n") == 5 and "| 1003 | 10 | True | 3.00 | 2.00 | 1.00 |" in table


@pytest.mark.parametrize(("te", "pitch", "dwell"), [(0.0, 1.0, 1), (TE, -1.0, 1), (TE, 1.0, 0)])
def test_bad_settings_are_refused(te, pitch, dwell):
    with pytest.raises(ValueError, match="must be > 0"):
        seek_metrics(te, np.array(Y), np.array(U), MODE, 10.0, pitch, dwell)


def test_mismatched_lengths_are_refused():
    with pytest.raises(ValueError, match="one non-zero length"):
        seek_metrics(TE, np.array(Y), np.array(U[:3]), MODE, 10.0, PITCH)
