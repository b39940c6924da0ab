"""The benchmark study through the engine: its baseline rows equal the independent reference loop's summary
(benchmark_reference, its own jit loop) within rounding; the table marks unstable gains; bad input is refused."""
from __future__ import annotations

import pytest
from hdd_tools.analysis.benchmark_reference import run_reference
from hdd_tools.experiments.benchmark_study import format_table, main, run_study
from hdd_tools.analysis.pes import summarise


@pytest.mark.parametrize("case", ["all", "rro"])
def test_study_baseline_equals_reference(case):
    rows = run_study(revolutions=6, controllers=["benchmark_baseline"], cases=[case])
    values = {} if case == "all" else {f"benchmark.{d}.enabled": d == case
                                       for d in ("force_noise", "sensor_noise", "flutter", "rro")}
    reference = summarise([r.score for r in run_reference(values, revolutions=6, seed=1)])
    ours = rows[0].summary
    assert ours is not None and ours.count == reference.count == 30
    for name in ("nrpe_3sigma_mean", "nrpe_3sigma_worst", "rpe_pp_mean", "rpe_pp_worst"):
        assert getattr(ours, name) == pytest.approx(getattr(reference, name), rel=1e-9), name


def test_unstable_gains_are_reported_not_scored():
    gains = {"pd": {"pd.kp": 2.0e4, "pd.kd": 8.0}}  # no derivative filter: the 4.1 kHz resonance goes unstable
    rows = run_study(revolutions=6, controllers=["pd"], cases=["all"], gains=gains)
    assert rows[0].summary is None and len(rows[0].unstable) > 0
    assert "unstable on variations" in format_table(rows)


@pytest.mark.parametrize("argv", [["-r", "3"], ["--seed", "-1"], ["--cases", "wind"], ["-p", "3"]])
def test_bad_arguments_are_refused(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
