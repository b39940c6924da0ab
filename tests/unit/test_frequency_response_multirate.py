"""A known multirate loop (a plant discretised by python-control at Ts/2, a law at Ts with two half-sample
commands) simulated at the fast rate, half-sample by half-sample: the responses the estimator reads off its
PES-rate recording against the lifted loop's analytic ones (analysis.frequency_response_lifting, G's polyphase
components from python-control); the PES of a fast-rate excitation against the aliasing formula; and the
benchmark's lifted plant model against the polyphase components of its fast model."""
from __future__ import annotations

import math

import control
import numpy as np
import pytest

from hdd_common.drive_geometry import TRACK_PITCH
from hdd_common.lti import StateSpace, lift_inputs
from hdd_controller_pkg.benchmark_baseline import error_to_command
from hdd_controller_pkg.excitation import Excitation
from hdd_tools.analysis.frequency_response import from_two_excitations
from hdd_tools.analysis.frequency_response_lifting import (fast_excitation_to_output, held_input, images,
                                                           polyphase_inputs)
from hdd_tools.analysis.frequency_response_models import deviation, law_model, settling_samples
from hdd_tools.design.models import plant_model
from hdd_tools.engine.run_config import build_run_config

TS = 1e-4  # PES sample time
TU = TS / 2  # input (half-sample) rate
PERIOD = 512
PERIODS = 40
SETTLE = 2


def continuous_plant() -> control.TransferFunction:
    """A 300 Hz mode (zeta 0.05, unit DC gain) with a 7 kHz resonance: above the PES Nyquist frequency (5 kHz),
    below the input rate's (10 kHz), so its image folds onto 3 kHz in the PES-rate plant."""
    w1, w2 = 2 * math.pi * 300.0, 2 * math.pi * 7000.0
    return (control.tf([w1 * w1], [1.0, 2 * 0.05 * w1, w1 * w1])
            * control.tf([w2 * w2], [1.0, 2 * 0.02 * w2, w2 * w2]))


def fast_plant() -> control.StateSpace:
    return control.ss(control.c2d(control.ss(continuous_plant()), TU, "zoh"))


def two_command_law() -> control.StateSpace:
    """Two commands per sample from the error: a lead PD on u_0 (feed-through of the current error) and the same
    PD low-passed at 2 kHz on u_1 (the second half-sample acts later: a different law, not a copy)."""
    a = math.exp(-2 * math.pi * 2000.0 * TS)
    pd = control.tf([0.8], [1.0], TS) + control.tf([2e-4 * (1 - a) / TS, -2e-4 * (1 - a) / TS], [1.0, -a], TS)
    b = math.exp(-2 * math.pi * 2000.0 * TS)
    lowpass = control.tf([1.0 - b, 0.0], [1.0, -b], TS)
    c0, c1 = control.ss(pd), control.ss(pd * lowpass)
    n0, n1 = c0.nstates, c1.nstates
    A = np.block([[c0.A, np.zeros((n0, n1))], [np.zeros((n1, n0)), c1.A]])
    C = np.block([[c0.C, np.zeros((1, n1))], [np.zeros((1, n0)), c1.C]])
    return control.ss(A, np.vstack([c0.B, c1.B]), C, np.vstack([c0.D, c1.D]), TS)


def simulate(r_error: np.ndarray, r_input: np.ndarray, noise: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                  np.ndarray]:
    """The loop half-sample by half-sample: at k Ts the measured y (+ noise) and the error e = r_error - y give
    both commands; r_input (n, 2) is added to them and each is held for Ts/2. Returns e, u (n, 2), measured y."""
    p, c = fast_plant(), two_command_law()
    n = len(r_error)
    x, xc = np.zeros(p.nstates), np.zeros(c.nstates)
    e_out, u_out, y_out = np.empty(n), np.empty((n, 2)), np.empty(n)
    Cp = p.C[0]
    for k in range(n):
        y = float(Cp @ x) + noise[k]
        e = r_error[k] - y
        u = c.C @ xc + c.D[:, 0] * e
        xc = c.A @ xc + c.B[:, 0] * e
        for j in range(2):
            x = p.A @ x + p.B[:, 0] * (u[j] + r_input[k, j])
        e_out[k], u_out[k], y_out[k] = e, u, y
    return e_out, u_out, y_out


def excitation(amplitude: float, sample_time: float = TS, period: int = PERIOD, f_max: float = 4500.0
               ) -> Excitation:
    return Excitation("multisine", "input", amplitude, 20.0, f_max, period, 0.0, 1.0, sample_time)


def test_the_closed_loop_is_stable():
    lifted = lift_inputs(StateSpace(*(np.asarray(m) for m in control.ssdata(fast_plant())), TU), 2)
    c = two_command_law()
    A = np.block([[lifted.A - lifted.B @ c.D @ lifted.C, lifted.B @ c.C], [-c.B @ lifted.C, c.A]])
    assert np.max(np.abs(np.linalg.eigvals(A))) < 0.999


def test_held_input_of_the_polyphase_components_is_the_zoh_plant_at_ts():
    """Holding the command over both half-samples is a ZOH at Ts: sum_j P_j = c2d(G, Ts) (python-control)."""
    f = np.linspace(10.0, 4990.0, 300)
    want = np.asarray(control.c2d(control.ss(continuous_plant()), TS, "zoh")(np.exp(2j * math.pi * f * TS))).ravel()
    np.testing.assert_allclose(held_input(fast_plant(), f, 2), want, rtol=1e-8)


def test_measured_pes_rate_responses_of_a_multirate_loop_are_the_lifted_ones():
    n = PERIOD * (SETTLE + PERIODS)
    noise = np.random.default_rng(3).normal(0.0, 1e-4, n)
    r_error = excitation(0.05).signal(n)
    r_held = excitation(0.2).signal(n)
    e, u, y = simulate(r_error, np.zeros((n, 2)), noise)
    _, _, y_in = simulate(np.zeros(n), np.column_stack([r_held, r_held]), noise)
    k = SETTLE * PERIOD
    est = from_two_excitations(r_error[k:], e[k:], u[k:], y[k:], r_held[k:], y_in[k:], TS, PERIOD)
    f = est.S.frequency
    excited = np.zeros(len(f), dtype=bool)
    excited[excitation(1.0).bins()] = True
    Pj = polyphase_inputs(fast_plant(), f, 2)
    Cj = np.asarray(two_command_law()(np.exp(2j * math.pi * f * TS)))[:, 0]
    L = np.sum(Pj * Cj, axis=0)
    S = 1.0 / (1.0 + L)
    for name, measured, want in (("P", est.P, Pj.sum(axis=0)), ("C_0", est.C[0], Cj[0]), ("C_1", est.C[1], Cj[1]),
                                 ("L", est.L, L), ("S", est.S, S), ("T", est.T, 1.0 - S)):
        d = deviation(measured, want, excited)
        assert d.coherent_fraction > 0.6, (name, d)  # P: the plant falls into the noise near Nyquist
        assert d.within(1.0, 5.0), (name, d)
    # Not a test that cannot fail: the fast-rate plant G(w) is not what the PES-rate loop sees (the 7 kHz
    # resonance's image at 3 kHz is in P, not in G), nor is the single-rate L = P C_0.
    assert not deviation(est.P, images(fast_plant(), f, 2)[0], excited).within(1.0, 5.0)
    assert not deviation(est.L, Pj.sum(axis=0) * Cj[0], excited).within(1.0, 5.0)


def test_a_fast_rate_excitation_reaches_the_pes_with_its_alias():
    """r at the input rate (a different value each half-sample, a multisine of 2 x PERIOD half-samples over the
    whole band below 10 kHz): over one steady period the PES-rate spectrum of y is S (1/2) (G R)(f) + (G R)(image),
    the image of bin k being fast bin k + PERIOD; the single-rate reading y / R = S G / 2 misses the alias."""
    n = PERIOD * (SETTLE + 8)
    r_fast = excitation(0.1, TU, 2 * PERIOD, 9500.0).signal(2 * n)
    zero = np.zeros(n)
    _, _, y = simulate(zero, r_fast.reshape(n, 2), zero)
    last = y[-PERIOD:]
    Y = np.fft.fft(last)
    R = np.fft.fft(r_fast[-2 * PERIOD:])
    k = np.arange(1, PERIOD // 2)
    f = k / (PERIOD * TS)
    Pj = polyphase_inputs(fast_plant(), f, 2)
    Cj = np.asarray(two_command_law()(np.exp(2j * math.pi * f * TS)))[:, 0]
    S = 1.0 / (1.0 + np.sum(Pj * Cj, axis=0))
    want = S * fast_excitation_to_output(fast_plant(), f, 2, np.array([R[k], R[k + PERIOD]]))
    np.testing.assert_allclose(Y[k], want, rtol=1e-6, atol=1e-9 * np.max(np.abs(Y)))
    naive = S * images(fast_plant(), f, 2)[0] * R[k] / 2
    assert np.max(np.abs(Y[k] - naive) / np.abs(Y[k])) > 0.5


def test_the_benchmark_lifted_plant_is_the_polyphase_of_its_fast_model():
    """design.models lifts the benchmark's Ts/2 model (with its input delay) by lift_inputs; python-control's
    evaluation of the fast model's polyphase components gives the same P_0, P_1."""
    model = plant_model(1, 0)
    fast, lifted = model.fast, model.lifted
    f = np.linspace(25.0, 13000.0, 400)
    want = np.asarray(control.ss(lifted.A, lifted.B, lifted.C, lifted.D, lifted.dt)(
        np.exp(2j * math.pi * f * lifted.dt)))[0]
    got = polyphase_inputs(control.ss(fast.A, fast.B, fast.C, fast.D, fast.dt), f, 2)
    np.testing.assert_allclose(got, want, rtol=1e-8)


def test_a_state_space_law_file_is_read_in_tracks_and_an_unstable_loop_refused(tmp_path):
    """law_model rescales a file's error unit to the track pitch (a law in units of 2 tracks has half the gain per
    track); settling_samples gives the slowest mode's 1e3 decay and refuses a loop that does not settle."""
    ts = 1.0 / 26400.0
    base = error_to_command(ts)
    path = tmp_path / "law.npz"
    np.savez(path, A=base.A, B=base.B, C=base.C, D=base.D, dt=ts, input_unit=2.0 * TRACK_PITCH)
    values = {"controller_type": "state_space", "sample_time": ts, "state_space.file": str(path)}
    law = law_model(values)
    np.testing.assert_allclose(law.B, base.B / 2.0)
    np.testing.assert_allclose(law.D, base.D / 2.0)
    plant = build_run_config("benchmark", None, [], []).plant
    full = settling_samples(plant, error_to_command(ts))
    assert 2048 < full < 20000  # the baseline's slowest closed-loop mode: ~6100 samples
    np.savez(path, A=base.A, B=-base.B, C=base.C, D=-base.D, dt=ts, input_unit=TRACK_PITCH)  # positive feedback
    with pytest.raises(ValueError, match="not stable"):
        settling_samples(plant, law_model(values))
