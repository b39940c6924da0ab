"""The learning study: its metrics against hand-worked values, its loop against the batch engine bit for bit, the
ideal feedforward and the friction ripple against their definitions, and the study's summary on a tiny grid."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from scripts import load_script
from hdd_plant_pkg.lugre import LuGre
from hdd_plant_pkg.parameters import validate_values
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.simulator import simulate
from hdd_tools.experiments import learning_curves
from hdd_tools.experiments.learning_curves import (mean_interval, period_metrics, simulate_learning,
                                                  static_feedforward_force)
from hdd_tools.experiments.learning_study import (NN_OFF, StudySize, periods_to_fraction, run_cells, summarize,
                                                 Config)
from hdd_tools.experiments.learning_tasks import FRICTIONS, TASKS, run_values, tuned_rise_nn

SINE = TASKS["paper_sine"]  # 200 samples per period


def _runs(controller: dict[str, object], periods: int, seeds=(1,), friction=None):  # type: ignore[no-untyped-def]
    return [run_values(SINE, controller, friction or {}, s, periods) for s in seeds]


def test_period_metrics_hand_worked() -> None:
    # periods of 2 samples: (3, -4) -> RMS sqrt((9 + 16) / 2), peak 4; (0, 0) -> 0, 0; (1, -1) -> 1, 1; 7 dropped
    rms, peak = period_metrics(np.array([3.0, -4.0, 0.0, 0.0, 1.0, -1.0, 7.0]), 2)
    assert rms.tolist() == [math.sqrt(12.5), 0.0, 1.0]
    assert peak.tolist() == [4.0, 0.0, 1.0]
    rms2, peak2 = period_metrics(np.array([[3.0, -4.0], [1.0, 1.0]]), 2)
    assert rms2[:, 0].tolist() == [math.sqrt(12.5), 1.0] and peak2[:, 0].tolist() == [4.0, 1.0]


def test_mean_interval_hand_worked_and_scipy() -> None:
    # [1, 2, 3]: mean 2, sample std 1; Student's t with 2 degrees of freedom has the closed-form quantile
    # t_p = (2p - 1) / sqrt(2 p (1 - p)): t_0.975 = 0.95 / sqrt(0.04875) = 4.3027 -> half-width t / sqrt(3) = 2.4841
    mean, half = mean_interval(np.array([1.0, 2.0, 3.0]))
    assert mean == 2.0
    assert half == pytest.approx(0.95 / math.sqrt(0.04875) / math.sqrt(3.0), rel=1e-9)  # scipy ppf: ~1e-11
    x = np.array([[0.3, 1.0], [0.1, 4.0], [0.7, 2.5], [0.2, 2.0]])
    m, h = mean_interval(x)
    lo, hi = stats.t.interval(0.95, 3, loc=x.mean(axis=0), scale=stats.sem(x, axis=0))
    assert np.allclose(m - h, lo, rtol=1e-12) and np.allclose(m + h, hi, rtol=1e-12)
    assert np.isnan(mean_interval(np.array([1.0]))[1])


def test_periods_to_fraction_hand_worked() -> None:
    reference = np.full((1, 10), 10.0)
    # the change against the reference: -1, -2, -3, then -4 from period 3 on: 90 % of -4 reached at period 3
    rms = reference - np.array([[1.0, 2.0, 3.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0]])
    assert periods_to_fraction(rms, reference, 0.9) == 3
    assert periods_to_fraction(reference.copy(), reference, 0.9) is None  # nothing to learn


def test_nn_off_curve_equals_rise_alone_bit_for_bit() -> None:
    """The learning curve with the NN off is RISE alone's (simulate, nn.enabled false) period by period, bit for
    bit; so is the NN on with K = 0 (its weights stay 0, F_hat = 0)."""
    off = {**tuned_rise_nn(), "nn.enabled": False}
    periods = 6
    plant, ctrl = _runs(off, periods)[0]
    traj = simulate(plant, ctrl)
    rms, peak = period_metrics(traj.qd - traj.q, SINE.period_samples)
    curves = simulate_learning([(plant, ctrl)], periods, SINE.period_samples)
    assert curves.rms[0].tolist() == rms.tolist()
    assert curves.peak[0].tolist() == peak.tolist()
    assert np.all(rms > 0.0)
    k0 = simulate_learning(_runs({**tuned_rise_nn(), "nn.K": 0.0}, periods), periods, SINE.period_samples)
    assert k0.rms.tolist() == curves.rms.tolist() and k0.peak.tolist() == curves.peak.tolist()


def test_nn_on_curve_and_weights_equal_the_batch_engine() -> None:
    """With the NN learning, per-period RMS, peak and ||W|| at each period's end equal the batch engine's records;
    the batch (other runs beside it) and the noise chunk size change no bit."""
    periods = 4
    nn = {**tuned_rise_nn(), "nn.K": 1e9, "nn.kappa": 0.0}
    runs = _runs(nn, periods, seeds=(3, 4)) + _runs({**nn, "nn.enabled": False}, periods, seeds=(5,))
    bt = simulate_batch(runs, keep_weights=False)
    n = SINE.period_samples
    curves = simulate_learning(runs, periods, n, workers=2)
    rms, peak = period_metrics(bt.qd - bt.q, n)
    assert curves.rms.tolist() == rms.tolist() and curves.peak.tolist() == peak.tolist()
    assert curves.weight_norm.tolist() == bt.weight_norm[:, n - 1::n].tolist()
    assert curves.weight_norm[0, -1] > 0.0 and curves.weight_norm[2, -1] == 0.0
    assert curves.f_hat_peak[0].tolist() == np.max(np.abs(bt.nn_output.reshape(3, periods, n)), axis=2)[0].tolist()
    alone = simulate_learning(runs[1:2], periods, n)
    assert alone.rms[0].tolist() == curves.rms[1].tolist()
    old = learning_curves.CHUNK
    try:
        learning_curves.CHUNK = 37  # noise drawn 37 samples at a time: the same stream
        chunked = simulate_learning(runs, periods, n)
    finally:
        learning_curves.CHUNK = old
    assert chunked.rms.tolist() == curves.rms.tolist()


def test_static_feedforward_is_the_steady_lugre_force() -> None:
    plant = run_values(SINE, {}, {}, 1, 1)[0]
    # g(1 mm/s) = fc + (fs - fc) e^-1 = 1 + 0.5 e^-1; + s2 v = 0.4 * 1e-3
    assert static_feedforward_force(plant, 0.0, 1e-3) == pytest.approx(1.0 + 0.5 * math.exp(-1.0) + 4e-4, rel=1e-9)
    assert static_feedforward_force(plant, 0.0, -1e-3) == pytest.approx(-(1.0 + 0.5 * math.exp(-1.0) + 4e-4),
                                                                       rel=1e-9)
    assert static_feedforward_force(plant, 0.0, 0.0) == 0.0
    rippled = run_values(SINE, {}, FRICTIONS["all_changed"], 1, 1)[0]
    # fc 2, fs 3, vs 1e-4: at 1e-4 m/s g = 2 + e^-1; ripple at q = 2.5 um = a quarter wavelength: x (1 + 0.3)
    assert static_feedforward_force(rippled, 2.5e-6, 1e-4) == pytest.approx((2.0 + math.exp(-1.0) + 4e-5) * 1.3,
                                                                          rel=1e-9)


def test_ideal_feedforward_changes_the_command_only_when_asked() -> None:
    periods = 3
    off = {**tuned_rise_nn(), "nn.enabled": False}
    runs = _runs(off, periods) * 4
    c = simulate_learning(runs, periods, SINE.period_samples, ["none", "static", "dynamic", "inverse"])
    assert len({tuple(r) for r in c.rms.tolist()}) == 4
    with pytest.raises(ValueError, match="ideal_feedforward"):
        simulate_learning(runs[:1], periods, SINE.period_samples, ["perfect"])
    with pytest.raises(ValueError, match="periods"):
        simulate_learning(runs[:1], 0, SINE.period_samples)


def test_friction_ripple_scales_the_plant_friction() -> None:
    base = {**tuned_rise_nn(), "nn.enabled": False}
    plant, ctrl = run_values(TASKS["fast_track"], base, FRICTIONS["ripple"], 1, 1)
    traj = simulate(plant, ctrl, 300)
    lg = LuGre()
    k = 2.0 * math.pi / 1e-5
    expected = [lg.force(v, z) * (1.0 + 0.3 * math.sin(k * q)) for q, v, z in zip(traj.q, traj.q_dot, traj.z)]
    assert np.allclose(traj.friction, expected, rtol=1e-12, atol=1e-15)
    assert np.ptp(traj.q) > 1e-6  # the head moved across a good part of a wavelength
    none = simulate({**plant, "friction_ripple.amplitude": 0.0}, ctrl, 300)
    paper = simulate(run_values(TASKS["fast_track"], base, {}, 1, 1)[0], ctrl, 300)
    assert none.q.tolist() == paper.q.tolist()  # amplitude 0 is the paper's plant, bit for bit
    assert validate_values({"friction_ripple.amplitude": 1.5})
    assert validate_values({"friction_ripple.wavelength": 0.0})
    assert not validate_values({"friction_ripple.amplitude": 0.3, "friction_ripple.wavelength": 2e-6})


def test_summary_of_a_tiny_grid() -> None:
    size = StudySize(periods=4, seeds=2, friction_seeds=2, late=2, tasks=("paper_sine",))
    learn = Config("learn", {"nn.K": 1e9, "nn.kappa": 0.0})
    cells = run_cells("sweep", [NN_OFF, learn], ["paper"], 2, size, 1, progress=lambda _: None)
    rows = {r["config"]: r for r in summarize(cells, size)}
    assert rows["rise"]["change_late_rms_pct"] == {"mean": 0.0, "ci95": 0.0}
    off = cells[0].curves
    assert rows["rise"]["late_rms_nm"]["mean"] == pytest.approx(np.mean(off.rms[:, -2:]) * 1e9, rel=1e-12)
    assert rows["learn"]["weight_norm_end"]["mean"] > 0.0
    assert rows["learn"]["diverged"] == 0 and rows["learn"]["seeds"] == 2


def test_the_command_writes_the_report(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The study's command on a tiny grid: report, figures and numbers written; a bad size refused."""
    module = load_script("bringup_scripts/run_learning_study.py")
    assert module.main(["--periods", "4", "--seeds", "2", "--friction-seeds", "2", "--late", "2", "--tasks",
                        "paper_sine", "--workers", "1", "--out", str(tmp_path)]) == 0
    for name in ("report.md", "results.json", "learning_curves.png", "weights.png", "friction.png"):
        assert (tmp_path / name).stat().st_size > 0
    text = (tmp_path / "report.md").read_text()
    assert "## Verdict" in text and "rows sweep / <task> / paper / `rise+nn tuned`" in text
    with pytest.raises(SystemExit):
        module.main(["--seeds", "1", "--out", str(tmp_path)])
    with pytest.raises(SystemExit):
        module.main(["--periods", "0", "--out", str(tmp_path)])
