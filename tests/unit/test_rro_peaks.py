"""The RRO add-on peak filters (design.rro_peaks): the oscillator's residue against its transfer function
evaluated directly, the parallel connection against the sum of the two responses, and the designed loop's
sensitivity at the kept harmonics (zero: an internal model) and RPE in closed form."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hdd_controller_pkg.benchmark_baseline import baseline_controller
from hdd_plant_pkg.benchmark import SAMPLE_TIME, SECTORS_PER_REVOLUTION
from hdd_plant_pkg.benchmark.disturbances import rro_revolution
from hdd_plant_pkg.benchmark.parameter_sets import DISTURBANCE_SETS
from hdd_tools.analysis.closed_loop import closed_loop, score, sensitivity
from hdd_tools.design.designs import LQG_KNOBS, PEAK_SETTINGS, every_plant
from hdd_tools.design.models import disturbance_model, plant_model
from hdd_tools.design.multimodel import design
from hdd_tools.design.rro_peaks import PeakSettings, choose_peaks, parallel, peak_bank

DIST = disturbance_model(1)


def response(sys, z: complex) -> np.ndarray:
    return sys.C @ np.linalg.solve(z * np.eye(sys.num_states) - sys.A, sys.B) + sys.D


def test_peak_bank_has_the_given_residue_and_equal_outputs():
    w, r = 2 * math.pi * 7 / 220, 0.3 - 0.2j
    bank = peak_bank([w], [r], 2, 1.0, SAMPLE_TIME)
    pole = complex(math.cos(w), math.sin(w))
    for eps in (1e-4, 1e-6):
        z = pole * (1 + eps)
        h = response(bank, z)
        assert h[0, 0] == h[1, 0]
        assert (z - pole) * h[0, 0] == pytest.approx(r, rel=10 * eps)


def test_parallel_is_the_sum_of_the_responses():
    base = baseline_controller(SAMPLE_TIME)
    bank = peak_bank([0.1, 0.2], [0.01j, -0.02], base.num_outputs, 0.99, SAMPLE_TIME)
    both = parallel(base, bank)
    z = complex(math.cos(0.3), math.sin(0.3))
    assert np.allclose(response(both, z), response(base, z) + response(bank, z), rtol=1e-12)


def test_phase_spread_decides_which_harmonics_get_a_peak():
    base = design(LQG_KNOBS, DIST)
    plants = [plant_model(1, i) for i in (0, 14)]
    _, tight = choose_peaks(base, plants, DIST, PeakSettings((1, 2, 3), max_phase_spread_deg=0.0), 220)
    assert not any(c.kept for c in tight)  # two plants never have exactly the same phase
    _, loose = choose_peaks(base, plants, DIST, PeakSettings((1, 2, 3), max_phase_spread_deg=89.0), 220)
    assert all(c.kept and c.margin > 0.9 for c in loose)  # low harmonics: the plants' phases nearly agree


def test_designed_peaks_null_the_sensitivity_at_the_kept_harmonics_and_halve_the_rpe():
    base = design(LQG_KNOBS, DIST)
    controller, choices = choose_peaks(base, every_plant(), DIST, PEAK_SETTINGS, SECTORS_PER_REVOLUTION)
    kept = np.array([c.harmonic for c in choices if c.kept]) / (SECTORS_PER_REVOLUTION * SAMPLE_TIME)
    assert len(kept) > 30
    rro = rro_revolution(DISTURBANCE_SETS[1], 1)
    for i in (0, 14):
        plant = plant_model(1, i)
        s = np.abs(sensitivity(closed_loop(plant, DIST, controller), kept, SAMPLE_TIME))
        s0 = np.abs(sensitivity(closed_loop(plant, DIST, base), kept, SAMPLE_TIME))
        assert np.all(s < 1e-6 * s0)
        with_peaks = score(plant, DIST, controller, rro)
        baseline = score(plant, DIST, baseline_controller(SAMPLE_TIME), rro)
        assert with_peaks.rpe_pp < 0.5 * baseline.rpe_pp
