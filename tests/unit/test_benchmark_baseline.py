"""The benchmark's example controller (PID + 2x multirate notches) and the reference closed loop.

Oracles: the transfer function as followdemo.m writes it (scipy.signal.dfreqresp), scipy.signal.dlsim of the
closed loop as one LTI, python-control's stability margins, and the ranges of example1/evperf.m's summary plots."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as sig

from hdd_common.lti import StateSpace, simulate
from hdd_controller_pkg.benchmark_baseline import (
    NOTCH_FILTERS,
    BaselineController,
    baseline_controller,
    notch,
    pid,
)
from hdd_plant_pkg.benchmark import benchmark_run, discrete_plant, num_variations
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME as TS
from hdd_tools.analysis.benchmark_reference import (
    closed_loop_state_space,
    main_crossover,
    main,
    run_reference,
    simulate_loop,
)


def _freqresp(s: StateSpace, w: np.ndarray) -> np.ndarray:
    import control

    return control.ss(s.A, s.B, s.C, s.D, s.dt).frequency_response(np.asarray(w, dtype=float)).complex.ravel()


def test_pid_is_followdemo_transfer_function() -> None:
    # followdemo.m lines 63-70: (2 [1 -1 0] + 0.05 [0 1 0] + 70 [1 -2 1]) / [1 -1 0] / 1665
    num = (2 * np.array([1, -1, 0]) + 0.05 * np.array([0, 1, 0]) + 70 * np.array([1, -2, 1])) / 1.665e3
    wT = np.array([0.01, 0.2, 1.0, 2.5])
    _, expected = sig.dfreqresp((num, [1.0, -1.0, 0.0], TS), wT)
    assert _freqresp(pid(TS), wT / TS) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("frequency", sorted(NOTCH_FILTERS))
def test_each_notch_has_its_minimum_at_its_frequency(frequency: int) -> None:
    f = np.linspace(0.5 * frequency, 1.5 * frequency, 4001)
    mag = np.abs(_freqresp(notch(frequency, TS / 2), 2 * math.pi * f))
    assert f[mag.argmin()] == pytest.approx(frequency, rel=0.01)
    assert mag.min() < 0.35 and abs(_freqresp(notch(frequency, TS / 2), [2 * math.pi * 100.0])[0]) > 0.9


def test_controller_wrapper_matches_the_state_space() -> None:
    pes = np.random.default_rng(1).standard_normal(300) * 0.05
    ctrl = BaselineController(TS)
    commands = np.array([ctrl.update(float(p)) for p in pes])
    assert ctrl.input_rate_factor == 2
    assert commands == pytest.approx(simulate(baseline_controller(TS), pes), rel=1e-13, abs=1e-18)
    ctrl.reset()
    assert ctrl.update(float(pes[0])) == pytest.approx(tuple(commands[0]))


def test_reference_loop_equals_scipy_dlsim_of_the_closed_loop() -> None:
    run = benchmark_run({}, 14, 3, 3000)
    controller = baseline_controller(TS)
    pes, _ = simulate_loop(run.plant, controller, run.disturbances.force, run.disturbances.output)
    cl = closed_loop_state_space(run.plant, controller)
    w = np.column_stack([run.disturbances.force, run.disturbances.output])
    _, expected, _ = sig.dlsim((cl.A, cl.B, cl.C, cl.D, TS), w)
    assert pes == pytest.approx(expected[:, 0], rel=1e-8, abs=1e-10)


@pytest.mark.parametrize("param_set", [1, 2])
def test_baseline_loop_is_stable_on_every_variation(param_set: int) -> None:
    controller = baseline_controller(TS)
    for index in range(num_variations(param_set)):
        cl = closed_loop_state_space(discrete_plant(param_set, index), controller)
        assert max(abs(np.linalg.eigvals(cl.A))) < 1.0, index


def test_baseline_crossover_is_followdemo_design_target() -> None:
    f_gc, pm, f_pc, gm = main_crossover(discrete_plant(1, 0))
    assert f_gc == pytest.approx(1000.0, rel=0.05)  # Freq_zc = 1000 Hz, followdemo.m line 63
    assert pm > 45.0 and gm > 3.0 and f_pc > f_gc


def test_short_reference_run_lands_in_evperf_plot_ranges() -> None:
    # evperf.m draws NRPE 3 sigma on [7, 10] and RPE p-p on [10, 14] % of track (lines 100, 111).
    (result,) = run_reference({}, revolutions=60, seed=1, variations=[0])
    assert 7.0 < result.score.nrpe_3sigma < 10.0
    assert 10.0 < result.score.rpe_pp < 14.0


def test_cli_refuses_bad_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--revolutions", "2"])
    assert main(["--variations", "99", "--revolutions", "4"]) == 2
    assert "variation" in capsys.readouterr().err
