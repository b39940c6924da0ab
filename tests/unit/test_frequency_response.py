"""Frequency responses measured through the running loop: the excitation added by the controller's law object
(what the node steps) on the benchmark plant (the plant node's object), P, C, L, S, T estimated by H1 from the
recorded signals, against the analytic responses of the known linear plant and law: within 1 dB and 5 deg
wherever the coherence is above 0.9."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_common.lti import StateSpace
from hdd_controller_pkg.benchmark_baseline import error_to_command
from hdd_controller_pkg.controllers import make_controller
from hdd_controller_pkg.excitation import Excitation
from hdd_controller_pkg.state_space import save_law
from hdd_plant_pkg.benchmark import SAMPLE_TIME, TRACK_PITCH
from hdd_plant_pkg.factory import make_plant
from hdd_tools.analysis.frequency_response import from_error_excitation, from_input_excitation
from hdd_tools.design.models import plant_model
from hdd_tools.engine.simulator import simulate

PERIOD = 1024
PERIODS = 64


def held_output_law() -> StateSpace:
    """The baseline's PID + notches with its first half-sample command on both inputs: a single-rate law (its
    loop is the SISO loop of the held-input plant)."""
    m = error_to_command(SAMPLE_TIME)
    return StateSpace(m.A, m.B, np.vstack([m.C[0], m.C[0]]), np.vstack([m.D[0], m.D[0]]), SAMPLE_TIME)


def freq(sys: StateSpace, f: np.ndarray, column: np.ndarray) -> np.ndarray:
    z = np.exp(2j * np.pi * np.maximum(f, 1.0) * SAMPLE_TIME)  # 1 Hz for the DC bin (the PID's pole at z = 1)
    b = sys.B @ column
    return np.array([(sys.C[0] @ np.linalg.solve(zi * np.eye(sys.num_states) - sys.A, b)
                      + (sys.D[0] @ column)) for zi in z])


def run_loop(path: str, point: str, amplitude: float) -> dict[str, np.ndarray]:
    n = PERIOD * (PERIODS + 1)
    plant = make_plant({"plant_model": "hdd_benchmark", "sample_time": SAMPLE_TIME, "num_samples": n,
                        "benchmark.rro.enabled": False})
    ctrl = make_controller({"sample_time": SAMPLE_TIME, "reference.type": "step", "reference.target": 0.0,
                            "controller_type": "state_space", "state_space.file": path,
                            "excitation.kind": "multisine", "excitation.point": point,
                            "excitation.amplitude": amplitude, "excitation.f_min": 50.0,
                            "excitation.f_max": 12000.0, "excitation.period": PERIOD,
                            "excitation.duration": n * SAMPLE_TIME})
    y, u, r = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        y[k] = plant.measure(k)
        out = ctrl.update(k, y[k])
        u[k], r[k] = out.u_inputs[0], ctrl.excitation_at(k)
        plant.advance_commands(out.u_inputs)
    skip = PERIOD  # one period to settle
    return {"y": y[skip:] / TRACK_PITCH, "u": u[skip:], "r": r[skip:], "e": (r[skip:] - y[skip:]) / TRACK_PITCH}


def check(estimate, analytic: np.ndarray, excited: np.ndarray) -> int:
    good = excited & (estimate.coherence > 0.9)
    db = 20 * np.log10(np.abs(estimate.value[good]) / np.abs(analytic[good]))
    deg = np.degrees(np.angle(estimate.value[good] / analytic[good]))
    assert np.max(np.abs(db)) < 1.0, f"max |dB error| {np.max(np.abs(db)):.3f}"
    assert np.max(np.abs(deg)) < 5.0, f"max |deg error| {np.max(np.abs(deg)):.3f}"
    return int(good.sum())


@pytest.mark.parametrize("point", ["input", "error"])
def test_estimated_responses_match_the_analytic_ones(tmp_path, point):
    path = str(tmp_path / "held.npz")
    law = held_output_law()
    save_law(path, law, TRACK_PITCH)
    amplitude = 2e-3 if point == "input" else 0.3 * TRACK_PITCH  # rms: [A] at the input, [m] at the error
    sig = run_loop(path, point, amplitude)
    if point == "input":
        est = from_input_excitation(sig["r"], sig["u"], sig["y"], SAMPLE_TIME, PERIOD)
    else:
        sig["r"] = sig["r"] / TRACK_PITCH  # the error excitation in tracks, as e
        est = from_error_excitation(sig["r"], sig["e"], sig["u"], sig["y"], SAMPLE_TIME, PERIOD)
    f = est.P.frequency
    plant = plant_model(1, 0).lifted
    P = freq(plant, f, np.array([1.0, 1.0]))
    C = freq(law, f, np.array([1.0]))
    L = P * C
    S = 1.0 / (1.0 + L)
    exc = Excitation("multisine", point, 1.0, 50.0, 12000.0, PERIOD, 0.0, 1.0, SAMPLE_TIME)
    excited = np.zeros(len(f), dtype=bool)
    excited[exc.bins()] = True
    counts = [check(est.P, P, excited), check(est.C, C, excited), check(est.L, L, excited),
              check(est.S, S, excited), check(est.T, 1.0 - S, excited)]
    assert min(counts) > 0.3 * excited.sum()  # most of the band is compared, not a few bins


def test_engine_refuses_an_excitation():
    with pytest.raises(ValueError, match="engine runs no excitation"):
        simulate({"plant_model": "hdd_benchmark", "sample_time": SAMPLE_TIME, "num_samples": 100},
                 {"sample_time": SAMPLE_TIME, "controller_type": "pd", "excitation.kind": "multisine",
                  "excitation.amplitude": 1e-3})


def test_bad_excitation_is_refused():
    base = {"sample_time": SAMPLE_TIME, "controller_type": "pd", "excitation.kind": "swept_sine"}
    with pytest.raises(ValueError, match="Nyquist"):
        make_controller({**base, "excitation.f_max": 20000.0})
    with pytest.raises(ValueError, match="must be <"):
        make_controller({**base, "excitation.f_min": 5000.0, "excitation.f_max": 1000.0})
    with pytest.raises(ValueError, match="excitation.amplitude"):
        make_controller({**base, "excitation.amplitude": -1.0})


def test_multisine_has_its_rms_and_only_its_bins():
    exc = Excitation("multisine", "input", 0.3, 1000.0, 5000.0, 512, 0.0, 1.0, SAMPLE_TIME)
    s = exc.signal(512 * 4)
    assert np.sqrt(np.mean(s ** 2)) == pytest.approx(0.3, rel=1e-9)
    spectrum = np.abs(np.fft.rfft(s[:512]))
    on = np.zeros(len(spectrum), dtype=bool)
    on[exc.bins()] = True
    assert np.all(spectrum[~on] < 1e-9 * spectrum[on].max())
    assert np.allclose(s[:512], s[512:1024])  # periodic
