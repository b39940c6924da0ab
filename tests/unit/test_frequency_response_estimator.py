"""The H1 estimators against analytic responses on known linear discrete loops, simulated by scipy's dlsim
(the loop closed by python-control's interconnect, not by our code): a second-order plant under a PD-like law
with measurement noise, and a two-input (half-sample) plant under a two-output law with the two-run estimate;
the comparison and the sensitivity figures against hand-worked values; the analytic VCM loop against scipy's own
ZOH discretisation."""
from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.signal

from hdd_controller_pkg.excitation import Excitation
from hdd_tools.analysis.frequency_response import Response, from_input_excitation, from_two_excitations
from hdd_tools.analysis.frequency_response_models import (compared_bins, deviation, first_crossing,
                                                          sensitivity_figures, vcm_loop)

TE = 1e-4
PERIOD = 512
PERIODS = 48
SETTLE = 2


def excitation(amplitude: float) -> Excitation:
    return Excitation("multisine", "input", amplitude, 20.0, 4500.0, PERIOD, 0.0, 1.0, TE)


def z_of(f: np.ndarray) -> np.ndarray:
    return np.exp(2j * math.pi * f * TE)


def plant_and_law() -> tuple[control.StateSpace, control.StateSpace]:
    """A lightly damped second-order plant (300 Hz, zeta 0.05) by ZOH, and a lead PD with a filtered derivative."""
    w = 2 * math.pi * 300.0
    plant = control.c2d(control.ss(control.tf([w * w], [1.0, 2 * 0.05 * w, w * w])), TE, "zoh")
    a = math.exp(-2 * math.pi * 2000.0 * TE)
    law = control.ss(control.tf([1.0], [1.0], TE) * 0.8
                     + control.tf([2e-4 * (1 - a) / TE, -2e-4 * (1 - a) / TE], [1.0, -a], TE))
    return plant, law


def closed(plant, law, n_inputs: int):
    """The loop with inputs (r at the input(s), r_e at the error, measurement noise), outputs (u..., y, e)."""
    p = control.ss(plant.A, plant.B, plant.C, plant.D, TE, inputs=[f"u{j}" for j in range(n_inputs)],
                   outputs=["y"], name="P")
    c = control.ss(law.A, law.B, law.C, law.D, TE, inputs=["e"], outputs=[f"c{j}" for j in range(n_inputs)],
                   name="C")
    sums = [control.summing_junction([f"c{j}", "ri"], f"u{j}", dt=TE) for j in range(n_inputs)]
    err = control.summing_junction(["-y", "-n", "re"], "e", dt=TE)
    return control.interconnect([p, c, *sums, err], inputs=["ri", "re", "n"],
                                outputs=[*(f"u{j}" for j in range(n_inputs)), "y", "e"])


def simulate(loop, ri: np.ndarray, re: np.ndarray, noise: np.ndarray) -> np.ndarray:
    _, out, _ = scipy.signal.dlsim((loop.A, loop.B, loop.C, loop.D, TE), np.column_stack([ri, re, noise]))
    return out[SETTLE * PERIOD:]


def check(estimate: Response, analytic: np.ndarray, excited: np.ndarray) -> None:
    d = deviation(estimate, analytic, excited)
    assert d.compared > 0.5 * excited.sum(), f"only {d.compared} bins coherent"
    assert d.worst_db < 1.0 and d.worst_deg < 5.0, d


def test_input_excitation_on_a_second_order_loop_gives_P_C_L_S_T():
    plant, law = plant_and_law()
    loop = closed(plant, law, 1)
    n = PERIOD * (SETTLE + PERIODS)
    exc = excitation(0.2)
    r = exc.signal(n)
    noise = np.random.default_rng(3).normal(0.0, 2e-4, n)  # limits the coherence where |y| is small
    out = simulate(loop, r, np.zeros(n), noise)
    u, y = out[:, 0], out[:, 1] + noise[SETTLE * PERIOD:]  # the law sees the noisy measurement
    est = from_input_excitation(r[SETTLE * PERIOD:], u, y, TE, PERIOD)
    f = est.P.frequency
    excited = np.zeros(len(f), dtype=bool)
    excited[exc.bins()] = True
    z = z_of(f)
    P, C = plant(z), law(z)
    L = P * C
    S = 1.0 / (1.0 + L)
    for e, a in ((est.P, P), (est.C, C), (est.L, L), (est.S, S), (est.T, 1.0 - S)):
        check(e, a, excited)
    # Not a test that cannot fail: a plant 10 % off is caught.
    assert not deviation(est.P, 1.1 * P, excited).within()


def test_two_excitations_give_the_held_input_plant_of_a_two_command_loop():
    """A plant with two half-sample inputs (the lifted form of the 2x multirate loop) under a law with two
    commands: S, T, L = P_0 C_0 + P_1 C_1 and C_j from the error run, P_0 + P_1 from the input run."""
    plant, law = plant_and_law()
    # Two inputs: the second half-sample acts through a slower path (an independent, made-up split of B).
    two_in = control.ss(plant.A, np.hstack([0.6 * plant.B, 0.4 * (plant.A @ plant.B)]), plant.C,
                        np.zeros((1, 2)), TE)
    two_out = control.ss(law.A, law.B, np.vstack([law.C, 0.9 * law.C]), np.vstack([law.D, 0.9 * law.D]), TE)
    loop = closed(two_in, two_out, 2)
    n = PERIOD * (SETTLE + PERIODS)
    noise = np.random.default_rng(5).normal(0.0, 1e-4, n)
    r_error = excitation(0.05).signal(n)
    r_input = excitation(0.2).signal(n)
    zero = np.zeros(n)
    a = simulate(loop, zero, r_error, noise)
    b = simulate(loop, r_input, zero, noise)
    k = SETTLE * PERIOD
    est = from_two_excitations(r_error[k:], a[:, 3], a[:, :2], a[:, 2] + noise[k:], r_input[k:],
                               b[:, 2] + noise[k:], TE, PERIOD)
    f = est.S.frequency
    excited = np.zeros(len(f), dtype=bool)
    excited[excitation(1.0).bins()] = True
    z = z_of(f)
    Pj, Cj = two_in(z)[0], two_out(z)[:, 0]
    L = np.sum(Pj * Cj, axis=0)
    S = 1.0 / (1.0 + L)
    for e, want in ((est.P, Pj.sum(axis=0)), (est.C[0], Cj[0]), (est.C[1], Cj[1]), (est.L, L), (est.S, S),
                    (est.T, 1.0 - S)):
        check(e, want, excited)


def test_deviation_and_crossings_by_hand():
    f = np.array([10.0, 100.0, 1000.0, 10000.0])
    analytic = np.array([1.0, 2.0j, -3.0, 0.5])
    off = 10 ** (0.5 / 20) * np.exp(1j * math.radians(3.0))
    measured = Response(f, analytic * np.array([1.0, off, 1.0, 10.0]), np.array([0.95, 0.99, 0.91, 0.5]))
    d = deviation(measured, analytic, np.ones(4, dtype=bool))
    assert d.worst_db == pytest.approx(0.5) and d.worst_deg == pytest.approx(3.0)
    assert d.compared == 3 and d.coherent_fraction == pytest.approx(0.75)  # the 20 dB bin has coherence 0.5
    # |S| from -20 dB to 0 dB between 100 and 1000 Hz: -3 dB at 10^(2 + 17/20) Hz (linear in log f).
    s_db = np.array([-40.0, -20.0, 0.0, 6.0])
    assert first_crossing(f, s_db, -3.0, True) == pytest.approx(10 ** 2.85)
    assert math.isnan(first_crossing(f, s_db, 10.0, True))
    fig = sensitivity_figures(f, 10 ** (s_db / 20), np.array([100.0, 10.0, 0.1, 0.01]))
    assert fig.peak_db == pytest.approx(6.0) and fig.peak_hz == 10000.0
    assert fig.zero_db_hz == pytest.approx(1000.0) and fig.crossover_hz == pytest.approx(10 ** 2.5)


def test_vcm_loop_plant_is_the_zoh_discretised_presliding_plant():
    """P against scipy's cont2discrete of 1 / (M s^2 + (s1 + s2) s + s0), M = inertia (1 + error)."""
    plant = {"inertia": 1.0, "inertia_error": 0.2, "lugre.sigma0": 1e5, "lugre.sigma1": 316.0, "lugre.sigma2": 0.4}
    ctrl = {"controller_type": "pd", "sample_time": 5e-5, "pd.kp": 2e7, "pd.kd": 1e3, "derivative_cutoff_hz": 0.0}
    f = np.array([30.0, 300.0, 3000.0])
    loop = vcm_loop(plant, ctrl, f)
    num, den, _ = scipy.signal.cont2discrete(([1.0], [1.2, 316.4, 1e5]), 5e-5, "zoh")
    z = np.exp(2j * math.pi * f * 5e-5)
    want = np.polyval(num[0], z) / np.polyval(den, z)
    assert np.allclose(loop.P, want, rtol=1e-9)
    pd = 2e7 + 1e3 * (1 - 1 / z) / 5e-5  # kp + kd (y_k - y_k-1) / Te
    assert np.allclose(loop.C[0], pd, rtol=1e-12)
    assert np.allclose(loop.S, 1 / (1 + want * pd), rtol=1e-9) and np.allclose(loop.S + loop.T, 1.0)


def test_benchmark_comparison_leaves_out_the_spindle_harmonic_bins():
    """220 sectors a revolution: bin k of a 1024-sample period is on a spindle harmonic iff 220 k / 1024 is an
    integer, i.e. k = 256 (6600 Hz) below the Nyquist bin."""
    exc = Excitation("multisine", "error", 1.0, 50.0, 12000.0, 1024, 0.0, 1.0, 1 / 26400)
    vcm = compared_bins(exc, "lugre_vcm", 513)
    hdd = compared_bins(exc, "hdd_benchmark", 513)
    assert vcm[exc.bins()].all() and vcm.sum() == exc.bins().size
    assert np.flatnonzero(vcm & ~hdd).tolist() == [256] and not (hdd & ~vcm).any()
