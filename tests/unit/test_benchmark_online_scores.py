"""PES scores without records: the engine's online sums (engine.pes_sums, run_benchmark_pes_sums) scored by
pes.score_pes_sums against the recorded y and qd scored by pes.score_pes (the benchmark's definitions), on
nominal and varied plants, two seeds, three controllers: RPE (per sector), RPE p-p and TPE p-p bit for bit, NRPE
and total 3 sigma to pes.ONLINE_RTOL; the same refusals; sums independent of the window; a sweep's online rows
equal to its recorded rows."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hdd_controller_pkg import kernels as ck
from hdd_plant_pkg import kernels as pk
from hdd_plant_pkg.benchmark import SAMPLE_TIME, SECTORS_PER_REVOLUTION, TRACK_PITCH
from hdd_tools.engine.benchmark_runs import run_benchmark_pes_sums, run_benchmark_series
from hdd_tools.engine.pes_sums import PesSums, accumulate_pes
from hdd_tools.experiments.benchmark_study import controller_values, plant_values
from hdd_tools.analysis.pes import (ONLINE_RTOL, PERCENT_PER_TRACK, position_error_tracks, score_pes,
                                      score_pes_sums, transient_samples)
from hdd_tools.analysis.scorer import ScoreError, pes_of_run, pes_of_sums, pes_sums_arguments
from hdd_tools.experiments.sweep.plan import SweepPlan
from hdd_tools.experiments.sweep.tasks import PES_METRICS, run_batch, same_pes_scores

SKIP = transient_samples(SAMPLE_TIME)
TAIL = 37  # samples after the last complete revolution: they count for the total 3 sigma and TPE only
N = 12 * SECTORS_PER_REVOLUTION + SKIP + TAIL
# (variation, seed, controller): the nominal plant (variation 0) and varied ones, seeds 1 and 2
RUNS = ((0, 1, "benchmark_baseline"), (0, 2, "benchmark_baseline"), (14, 1, "pd"), (14, 2, "rise_nn"),
        (25, 2, "pd"), (29, 1, "benchmark_baseline"))


def _runs(n: int = N) -> list:
    return [(plant_values("all", v, 1, s, n), controller_values(c)) for v, s, c in RUNS]


def _close(online: float, recorded: float) -> bool:
    return abs(online - recorded) <= ONLINE_RTOL * abs(recorded)


def _score(sums: PesSums, i: int):
    return score_pes_sums(sums.sector_sum[i], sums.shift[i], sums.shifted_sum[i], sums.shifted_square[i],
                          sums.tail[i, :sums.tail_samples], sums.extremes[i, 0], sums.extremes[i, 1],
                          bool(sums.finite[i]), sums.revolutions, SKIP)


@pytest.fixture(scope="module")
def both():
    runs = _runs()
    return run_benchmark_series(runs, workers=2), run_benchmark_pes_sums(runs, **pes_sums_arguments(SAMPLE_TIME),
                                                                        workers=2)


def test_online_scores_equal_the_recorded_ones(both):
    series, online = both
    assert online.num_samples == N and np.array_equal(online.diverged_at, series.diverged_at)
    assert (online.sums.revolutions, online.sums.tail_samples) == (12, TAIL)
    worst = 0.0
    for i in range(len(RUNS)):
        recorded = score_pes(position_error_tracks(series.y[i], series.qd[i], TRACK_PITCH), SECTORS_PER_REVOLUTION,
                             SKIP)
        score = _score(online.sums, i)
        assert np.array_equal(score.rpe, recorded.rpe), i  # the per-sector mean over revolutions, bit for bit
        assert (score.rpe_pp, score.tpe_pp, score.revolutions) == (recorded.rpe_pp, recorded.tpe_pp, 12), i
        assert _close(score.nrpe_3sigma, recorded.nrpe_3sigma) and _close(score.total_3sigma, recorded.total_3sigma)
        assert np.allclose(score.nrpe_sigma_per_sector, recorded.nrpe_sigma_per_sector, rtol=ONLINE_RTOL, atol=0.0)
        worst = max(worst, abs(score.nrpe_3sigma / recorded.nrpe_3sigma - 1),
                    abs(score.total_3sigma / recorded.total_3sigma - 1))
        # the scorer's dict, as a row is made of it
        a, b = pes_of_run(series.y[i], series.qd[i], SAMPLE_TIME), pes_of_sums(online.sums, i, SAMPLE_TIME)
        assert a.keys() == b.keys() and a["rpe_pp_percent_track"] == b["rpe_pp_percent_track"]
    assert 5.0 < score.nrpe_3sigma < 12.0  # every disturbance on, stable: the benchmark's range
    assert worst < ONLINE_RTOL


def test_sums_do_not_depend_on_the_window_or_threads(both):
    _, reference = both
    for window, workers in ((1, 1), (7, 2), (SECTORS_PER_REVOLUTION + 3, 1), (10 * N, 1)):
        other = run_benchmark_pes_sums(_runs(), **pes_sums_arguments(SAMPLE_TIME), window=window, workers=workers)
        for name in ("sector_sum", "shift", "shifted_sum", "shifted_square", "tail", "extremes", "finite"):
            assert np.array_equal(getattr(other.sums, name), getattr(reference.sums, name)), (name, window)


def _synthetic(x: np.ndarray, sectors: int, skip: int) -> PesSums:
    """The sums of a PES sequence x (already in its unit: pitch 1, scale 1), fed through accumulate_pes in
    windows of 5 samples."""
    runs, n = 1, x.size
    meas = np.zeros((runs, n, len(pk.MEASUREMENT_FIELDS)))
    ctrl = np.zeros((runs, n, len(ck.OUTPUT_FIELDS)))
    y, qd = pk.MEASUREMENT_FIELDS.index("y"), ck.OUTPUT_FIELDS.index("qd")
    meas[0, :, y] = x + 3.0
    ctrl[0, :, qd] = 3.0
    sums = PesSums.allocate(runs, n, skip, sectors)
    for k0 in range(0, n, 5):
        k1 = min(n, k0 + 5)
        accumulate_pes(meas[:, k0:k1], ctrl[:, k0:k1], y, qd, k0, k1, skip, sectors, sums.revolutions, 1.0, 1.0,
                       sums.sector_sum, sums.shift, sums.shifted_sum, sums.shifted_square, sums.tail,
                       sums.extremes, sums.finite)
    return sums


def test_a_large_mean_against_a_small_spread_keeps_the_stated_rounding():
    """A PES whose mean is 1e6 times its spread: a plain sum of squares would lose every digit; the shifted sums
    keep ONLINE_RTOL. The oracle: score_pes on (x + 3) - 3, recomputed here from the same x."""
    rng = np.random.default_rng(7)
    sectors, skip = 16, 5
    x = 1e6 + np.sin(np.arange(skip + 40 * sectors + 9)) + rng.normal(0.0, 0.5, skip + 40 * sectors + 9)
    x = (x + 3.0) - 3.0  # the sequence accumulate_pes sees: (y - qd) with y = x + 3, qd = 3
    sums = _synthetic(x, sectors, skip)
    online = score_pes_sums(sums.sector_sum[0], sums.shift[0], sums.shifted_sum[0], sums.shifted_square[0],
                            sums.tail[0, :sums.tail_samples], sums.extremes[0, 0], sums.extremes[0, 1],
                            bool(sums.finite[0]), sums.revolutions, skip)
    recorded = score_pes(x, sectors, skip, scale=1.0)
    assert np.array_equal(online.rpe, recorded.rpe) and online.tpe_pp == recorded.tpe_pp
    assert _close(online.nrpe_3sigma, recorded.nrpe_3sigma) and _close(online.total_3sigma, recorded.total_3sigma)
    # by hand: the plain one-pass variance of the same sums, unshifted, is far off
    table = x[skip:skip + 40 * sectors].reshape(40, sectors)
    plain = (np.sum(table ** 2, axis=0) - np.sum(table, axis=0) ** 2 / 40) / 39
    assert not np.allclose(np.sqrt(np.abs(plain)), recorded.nrpe_sigma_per_sector, rtol=1e-6)


def test_the_same_refusals_as_the_recorded_scores():
    x = np.ones(SKIP + SECTORS_PER_REVOLUTION + 5)
    sums = _synthetic(x, SECTORS_PER_REVOLUTION, SKIP)
    with pytest.raises(ValueError, match=f"need at least 2 complete revolutions of 220 samples after skipping "
                                         f"{SKIP}, got 225 samples"):
        score_pes(x, SECTORS_PER_REVOLUTION, SKIP)
    with pytest.raises(ValueError, match=f"skipping {SKIP}, got 225 samples"):
        _score(sums, 0)
    x = np.ones(SKIP + 3 * SECTORS_PER_REVOLUTION)
    x[SKIP + 400] = math.inf
    sums = _synthetic(x, SECTORS_PER_REVOLUTION, SKIP)
    assert not sums.finite[0]
    with pytest.raises(ValueError, match="PES contains NaN or infinite values"):
        _score(sums, 0)
    with pytest.raises(ScoreError, match="PES scoring: PES contains NaN"):
        pes_of_sums(sums, 0, SAMPLE_TIME)
    with pytest.raises(ScoreError, match="track pitch must be finite and > 0"):
        pes_sums_arguments(SAMPLE_TIME, track_pitch=-1.0)
    for bad, message in ((dict(sectors=0), "sectors per revolution must be an integer >= 1"),
                         (dict(skip=-1), "skip must be an integer >= 0"), (dict(window=0), "window must be"),
                         (dict(pitch=0.0), "pitch must be finite and > 0"),
                         (dict(scale=math.nan), "scale finite")):
        with pytest.raises(ValueError, match=message):
            run_benchmark_pes_sums(_runs(3 * SECTORS_PER_REVOLUTION)[:1],
                                   **(pes_sums_arguments(SAMPLE_TIME) | bad))


def test_online_rows_agree_with_recorded_rows():
    plan = SweepPlan(scenario="benchmark", controllers=("benchmark_baseline", "pd"), seeds=(1, 2),
                     plant_variations=("nss_v1_00", "nss_v1_14"), overrides=(f"num_samples:={N}",))
    runs = plan.runs()
    online, recorded = run_batch("benchmark", runs, online=True), run_batch("benchmark", runs)
    for name in ("row", "num_samples", "diverged_at", "rpe_pp_pct", "tpe_pp_pct"):
        assert np.array_equal(online[name], recorded[name]), name
    for i in range(len(runs)):
        a, b = ({m: float(c[m][i]) for m in PES_METRICS} for c in (online, recorded))
        assert same_pes_scores(a, b), (i, a, b)
        assert not same_pes_scores(a, b | {"nrpe_3sigma_pct": b["nrpe_3sigma_pct"] * (1 + 10 * ONLINE_RTOL)})
        assert not same_pes_scores(a, b | {"rpe_pp_pct": math.nan})
    assert PERCENT_PER_TRACK == pes_sums_arguments(SAMPLE_TIME)["scale"]
