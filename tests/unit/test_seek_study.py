"""The seek study's loop (evaluation.seek_study.serve) scored by the scorer's seek function: what it serves is what
the metrics find, and the benchmark plant's seek test meets the benchmark's overshoot criterion."""
from __future__ import annotations

import pytest
from hdd_tools.experiments import seek_study as S

PITCH = 254e-9


def test_served_requests_are_found_and_scored_as_seeks():
    values = S.lugre_values("rise_nn")
    te = float(values["sample_time"])
    requests = [(10 * PITCH, 1e-3), (-5 * PITCH, 2e-3)]
    from hdd_plant_pkg.factory import make_plant

    trace = S.serve(make_plant({"num_samples": S.samples_needed(values, requests)}), values, requests)
    first, second = S.scored(trace, values)
    assert first.start_sample == S.START and first.target_position == 10 * PITCH
    assert second.target_position == -5 * PITCH and first.settled and second.settled
    assert first.length_tracks == pytest.approx(10, abs=0.2) and second.length_tracks == pytest.approx(15, abs=0.2)
    # After settling each request is followed for its service time: that is the residual window, to the sample.
    assert first.residual_samples == round(1e-3 / te) and second.residual_samples == round(2e-3 / te)
    assert second.start_sample + second.residual_samples + round(second.seek_time / te) <= trace.y.size


def test_a_benchmark_seek_meets_the_benchmarks_overshoot_criterion():
    m = S.benchmark_seek(10, "pd", 0)
    assert m.settled and m.overshoot_tracks < 0.5  # example2/00Readme.txt: > 0.5 track is undesirable
    assert 0 < m.seek_time < S.BENCHMARK_SEEK["seek.timeout"] and m.peak_command <= S.BENCHMARK_SEEK["u_max"]


def test_the_workload_serves_every_request(monkeypatch):
    monkeypatch.setattr(S, "WORKLOAD_REQUESTS", 4)
    seeks = S.workload()
    assert len(seeks) == 4 and all(s.settled for s in seeks)
    assert len({s.target_position for s in seeks}) == 4


def test_the_baseline_serves_requests_back_to_back_on_the_benchmark_plant():
    """Seek -> baseline -> seek -> baseline: the second seek starts from the baseline's state (its velocity
    estimate, last command); every seek length of the study settles on the nominal plant."""
    from hdd_plant_pkg.factory import make_plant

    values = S.benchmark_values("benchmark_baseline")
    requests = [(10 * S.BENCHMARK_PITCH, 2e-3), (-100 * S.BENCHMARK_PITCH, 2e-3)]
    pv = S.benchmark_plant_values("all", S.BENCHMARK_NOMINAL, S.BENCHMARK_SET, 1, S.samples_needed(values, requests))
    pv.update({f"benchmark.{name}.enabled": False for name in S.DISTURBANCES})
    pv["benchmark.seek_mode"] = True
    first, second = S.scored(S.serve(make_plant(pv), values, requests), values)
    assert first.settled and second.settled
    assert second.length_tracks == pytest.approx(110, abs=0.2) and second.overshoot_tracks < 0.5
    assert all(S.benchmark_seek(t, "benchmark_baseline", S.BENCHMARK_NOMINAL).settled for t in S.LENGTHS)


def test_the_benchmark_ptos_is_derived_from_the_plant():
    from hdd_plant_pkg.benchmark.model import plant_set

    for parameter_set in (1, 2):
        settings = S.benchmark_seek_settings(parameter_set)
        b, u_max = plant_set(parameter_set).input_gain, S.BENCHMARK_INPUT_LIMIT
        assert settings["seek.acceleration_gain"] == b and settings["u_max"] == u_max
        # The velocity limit is the discounted braking profile's speed at the longest seek: v^2 = 2 alpha b u e.
        v2 = 2 * settings["seek.discount_factor"] * b * u_max * S.LENGTHS[-1] * S.BENCHMARK_PITCH
        assert settings["seek.velocity_limit"] ** 2 == pytest.approx(v2, rel=1e-12)
