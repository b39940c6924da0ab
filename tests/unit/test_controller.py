"""hdd_controller_pkg: reference, derivative filter, RISE, NN, PD, controllers, parameters."""

import math

import numpy as np
import pytest

from hdd_controller_pkg.anti_windup import AW_NONE, integral_next
from hdd_controller_pkg.controllers import ControlOutput, make_controller
from hdd_controller_pkg.derivative import FilteredDifference
from hdd_controller_pkg.nn import grid_centres, nn_update, rbf_features
from hdd_controller_pkg.parameters import defaults, nn_scales, table1_gains, validate_values
from hdd_controller_pkg.pd import pd_law
from hdd_controller_pkg.reference import Reference
from hdd_controller_pkg.rise import rise_output, rise_rate


def _rise_sequence(e2s: list[float], te: float = 5e-5, ks: float = 1850.0, alpha2: float = 1500.0,
                   beta1: float = 1.0) -> list[float]:
    """mu_k of the sampled RISE law (no saturation, no anti-windup) for a sequence of e2_k."""
    integral, mus = 0.0, []
    for e2 in e2s:
        mus.append(rise_output(ks + 1.0, e2, e2s[0], integral))
        integral = integral_next(integral, te, rise_rate(ks + 1.0, alpha2, beta1, e2), 0.0, 0.0, AW_NONE, 1.0,
                                 0.0, 0.0)
    return mus


def test_reference_step_and_sine_derivatives() -> None:
    step = Reference("step", 1e-6, 2e-3)
    assert step(1.9e-3) == (0.0, 0.0, 0.0) and step(2e-3) == (1e-6, 0.0, 0.0)
    sine = Reference("sine", amplitude=2e-6, frequency=100.0)
    h = 1e-7
    for t in (0.0, 1.3e-3, 7.7e-3):
        qd, qd_dot, qd_ddot = sine(t)
        assert qd == pytest.approx(2e-6 * math.sin(200 * math.pi * t), abs=1e-18)
        assert qd_dot == pytest.approx((sine(t + h)[0] - sine(t - h)[0]) / (2 * h), rel=1e-6, abs=1e-12)
        assert qd_ddot == pytest.approx((sine(t + h)[1] - sine(t - h)[1]) / (2 * h), rel=1e-6, abs=1e-9)


def test_filtered_difference_hand_worked() -> None:
    te = 1e-3
    filt = FilteredDifference(te, math.log(2.0) / (2 * math.pi * te))  # pole a = 0.5
    assert filt.pole == pytest.approx(0.5)
    out = [filt.update(y) for y in (0.0, 1.0, 3.0, 6.0)]
    # v0 = 0; v1 = .5*0 + .5*1000 = 500; v2 = .5*500 + .5*2000 = 1250; v3 = .5*1250 + .5*3000
    assert out == pytest.approx([0.0, 500.0, 1250.0, 2125.0])
    raw = FilteredDifference(te, 0.0)
    assert [raw.update(y) for y in (0.0, 1.0, 3.0)] == pytest.approx([0.0, 1000.0, 2000.0])


def test_filtered_difference_ramp_slope() -> None:
    filt = FilteredDifference(5e-5, 3000.0)
    v = [filt.update(2e-3 * k * 5e-5) for k in range(200)]  # y = 2 mm/s * t
    assert v[-1] == pytest.approx(2e-3, rel=1e-9)


def test_rise_hand_worked_sequence() -> None:
    mu = _rise_sequence([1e-3, 2e-3, -1e-3, 0.5e-3])
    # I1 = 5e-5*(1851*1500*1e-3 + 1) = 0.138875;  mu1 = 1851*(2e-3 - 1e-3) + I1 = 1.989875
    # I2 = I1 + 5e-5*(1851*1500*2e-3 + 1) = 0.416575;  mu2 = 1851*(-2e-3) + I2 = -3.285425
    # I3 = I2 + 5e-5*(-1851*1500*1e-3 - 1) = 0.2777;  mu3 = 1851*(-0.5e-3) + I3 = -0.6478
    assert mu == pytest.approx([0.0, 1.989875, -3.285425, -0.6478], rel=1e-12, abs=1e-15)


def test_rbf_values_at_known_points() -> None:
    centres = grid_centres(3, 1.0)
    assert centres.shape == (27, 3) and centres[0].tolist() == [-1.0, -1.0, -1.0]
    sigma = np.empty(28)
    rbf_features(centres.ravel(), 1.0 / (2 * 0.25), 0.0, 0.0, 0.0, sigma)
    assert sigma[0] == 1.0
    assert sigma[1 + 13] == 1.0  # centre (0, 0, 0)
    assert sigma[1] == pytest.approx(math.exp(-3.0 / (2 * 0.25)))  # corner, ||x-c||^2 = 3
    rbf_features(centres.ravel(), 1.0 / (2 * 0.25), 1.0, 0.0, 0.0, sigma)
    assert sigma[1 + 22] == 1.0  # centre (1, 0, 0) is index 22


def test_nn_update_hand_worked() -> None:
    r = math.exp(-0.5)  # one centre at 0, x = (1, 0, 0) -> ||x - 0||^2 = 1, 2 w^2 = 2
    # Row 1 of two runs' arrays: state = (W (2), sigma (2), cache (4)), parameters = (padding, the centre).
    p, s, w_k = np.zeros((2, 4)), np.zeros((2, 8)), np.zeros((2, 2))
    w = s[1, 0:2]
    f1, ww = nn_update(p, s, w_k, 1, 1, 0, 2, 4, 2, 0.5, 1.0, 0.0, 0.0, 1e-3, 10.0, 0.5, 2.0, 0.0)
    # W1 = Te K (sigma e2 - kappa W0) = 0.01 * 2 * [1, r];  F_hat_1 = F_hat_0 + Te W0.sigma = 0
    assert (f1, ww) == (0.0, 0.0) and w.tolist() == pytest.approx([0.02, 0.02 * r])
    assert not s[0].any() and not w_k[0].any()  # the other run is untouched
    f2, ww = nn_update(p, s, w_k, 1, 1, 0, 2, 4, 2, 0.5, 1.0, 0.0, 0.0, 1e-3, 10.0, 0.5, 0.0, f1)
    # F_hat_2 = Te W1.sigma = 1e-3 (0.02 + 0.02 r^2);  W2 = W1 (1 - Te K kappa) = 0.995 W1
    assert f2 == pytest.approx(1e-3 * (0.02 + 0.02 * r * r)) and ww == pytest.approx(0.02 ** 2 * (1 + r * r))
    assert w.tolist() == pytest.approx([0.0199, 0.0199 * r]) and w_k[1].tolist() == pytest.approx([0.02, 0.02 * r])


def test_nn_against_numpy_reference() -> None:
    # An independent numpy transcription of eqs. 18-19; numpy sums in its own (CPU-dependent) order, so the two
    # agree to rounding, not bit for bit.
    rng = np.random.default_rng(5)
    centres = grid_centres(3, 1.0)
    inv = 1.0 / (2 * 0.5 ** 2)
    p, s, w_k = centres.ravel()[None, :], np.zeros((1, 28 + 28 + 4)), np.zeros((1, 28))
    w, sigma = s[0, :28], s[0, 28:56]
    w_ref, f, f_ref = np.zeros(28), 0.0, 0.0
    for _ in range(200):
        x, e2 = rng.uniform(-1.2, 1.2, 3), float(rng.normal()) * 1e-3
        s_ref = np.concatenate([[1.0], np.exp(-np.sum((centres - x) ** 2, axis=1) * inv)])
        f, _ = nn_update(p, s, w_k, 0, 0, 0, 28, 56, 28, inv, *x.tolist(), 5e-5, 5e6, 1e-4, e2, f)
        f_ref = f_ref + 5e-5 * float(w_ref @ s_ref)
        w_ref = w_ref + 5e-5 * 5e6 * (s_ref * e2 - 1e-4 * w_ref)
        np.testing.assert_allclose(sigma, s_ref, rtol=1e-14, atol=0)
    np.testing.assert_allclose(w, w_ref, rtol=1e-12, atol=1e-300)
    assert f == pytest.approx(f_ref, rel=1e-11)


def output(ctrl, k: int, y: float) -> ControlOutput:
    """update(k, y), then the sample's whole output (what the node records)."""
    ctrl.update(k, y)
    out = ctrl.last_output
    assert out is not None
    return out


def test_pd_hand_worked_and_saturation() -> None:
    assert pd_law(2e7, 1e3, 1e-7, 1e-4) == pytest.approx(2.1)
    ctrl = make_controller({"controller_type": "pd"})
    assert ctrl.controller_type == "pd"
    first = output(ctrl, 0, 0.0)  # e1 = 1 um -> Kp e1 = 20 V
    assert (first.u_raw, first.u, first.saturated) == (pytest.approx(20.0), 3.0, True)
    assert first.weights == () and first.e2 == 0.0
    ctrl = make_controller({"controller_type": "pd"})
    ctrl.update(0, 1e-6)
    out = ctrl.update(1, 1.05e-6)  # e1 = -5e-8 -> -1 V; e1' = -(5e-8/5e-5) = -1e-3 -> -1 V
    assert out.u == pytest.approx(-2.0) and not out.saturated
    assert ctrl.update(2, 1.05e-6).u == pytest.approx(-1.0)


def test_rise_nn_controller_first_samples() -> None:
    ctrl = make_controller({})
    assert ctrl.controller_type == "rise_nn"
    out0 = output(ctrl, 0, 0.0)
    assert out0.mu == 0.0 and out0.u == 0.0 and out0.nn_output == 0.0
    assert out0.e2 == pytest.approx(1500.0 * 1e-6)  # e1' = 0 at k = 0
    assert len(out0.weights) == 28 and out0.weight_norm == 0.0
    out1 = output(ctrl, 1, 0.0)
    # mu1 = I1 = Te ((ks+1) a2 e2 + b1) with e2 = 1.5e-3
    assert out1.mu == pytest.approx(5e-5 * (1851 * 1500 * 1.5e-3 + 1.0))
    command = ctrl.update(1, 0.0)
    assert ctrl.update(1, 0.0) is command and ctrl.last_output is out1  # repeated sample: same answer, no state change
    with pytest.raises(ValueError, match="out of order"):
        ctrl.update(5, 0.0)


def test_controller_parameters() -> None:
    d = defaults()
    assert (d["rise.alpha1"], d["rise.alpha2"], d["rise.ks"], d["rise.beta1"]) == (1500, 1500, 1850, 1)
    assert (d["pd.kp"], d["pd.kd"]) == (2e7, 1e3)
    assert table1_gains("sine")["rise.alpha1"] == 3000 and table1_gains("sine")["rise.alpha2"] == 2900
    reasons = validate_values({"rise.ks": -1.0, "pd.kd": math.nan, "reference.type": "ramp",
                               "nn.neurons": 2.0})
    for name in ("rise.ks", "pd.kd", "reference.type", "nn.neurons"):
        assert any(r.startswith(name + ":") for r in reasons), name
    assert any("nn.kappa" in r for r in validate_values({"nn.K": 1e8, "nn.kappa": 1.0}))
    with pytest.raises(ValueError, match="pd.kp"):
        make_controller({"pd.kp": -5.0})
    scales = nn_scales({**d, "reference.type": "sine"})
    w = 2 * math.pi * 100.0
    assert scales == pytest.approx((2e-6, 2e-6 * w, 2e-6 * w * w))
    assert nn_scales({**d, "reference.target": 0.0})[0] == 1e-6  # non-zero fallback


def test_reference_at_is_the_call_with_the_products_in_order() -> None:
    for a, f in ((2e-6, 100.0), (-1.5e-6, 333.0)):
        ref = Reference("sine", amplitude=a, frequency=f)
        for t in (0.0, 1.3e-3, 7.7e-3, 0.2):
            w = 2.0 * math.pi * f
            s = math.sin(w * t)
            expected = (a * s, a * w * math.cos(w * t), -a * w * w * s)  # the formula as written before
            assert ref.at(t) == ref(t) == expected
            assert [math.copysign(1.0, v) for v in ref.at(t)] == [math.copysign(1.0, v) for v in expected]
    # The derived products are not parameters: equality, hashing and repr see the five fields only.
    assert Reference("sine") == Reference("sine") and hash(Reference("sine")) == hash(Reference("sine"))
    assert "_w" not in repr(Reference("sine"))
    step = Reference("step", 1e-6, 2e-3)
    assert step.at(1.9e-3) == (0.0, 0.0, 0.0) and step.at(2e-3) == (1e-6, 0.0, 0.0)


def test_rise_nn_controller_reports_w_k_and_never_rewrites_it() -> None:
    from hdd_controller_pkg import kernels

    ctrl = make_controller({"reference.type": "sine"})
    for k in range(60):
        w_k = ctrl.state[kernels.X_W:kernels.X_W + 28]  # W_k before the update of sample k
        out = output(ctrl, k, 1e-7 * math.sin(k))
        assert out.weights == tuple(w_k.tolist()) and all(type(v) is float for v in out.weights)
        assert out.weight_norm == pytest.approx(math.sqrt(float(w_k @ w_k)), rel=1e-14, abs=1e-300)
        w_next = ctrl.state[kernels.X_W:kernels.X_W + 28]
        assert out.e2 == 0.0 or not np.array_equal(w_next, w_k)  # W_{k+1} moved on, W_k as reported stays
    assert any(out.weights)
    off = make_controller({"nn.enabled": False})
    outs = [output(off, k, 0.0) for k in range(3)]
    assert outs[0].weights == (0.0,) * 28 and outs[2].nn_output == 0.0 and outs[2].weight_norm == 0.0


def test_saturation_flags_match_sat() -> None:
    from hdd_common.saturation import sat

    for y in (0.0, 0.9e-6, 1e-6, 1.1e-6, 1.3e-6, 5e-6, -5e-6):
        pd = make_controller({"controller_type": "pd"})
        out = pd.update(0, y)
        assert out.u == sat(out.u_raw, 3.0) and out.saturated == (abs(out.u_raw) > 3.0)
        rise = make_controller({"u_max": 1e-3})
        rise.update(0, y)
        out = rise.update(1, y)
        assert out.u == sat(out.u_raw, 1e-3) and out.saturated == (abs(out.u_raw) > 1e-3)


@pytest.mark.parametrize("law", ["pd", "rise_nn", "pid", "benchmark_baseline"])
def test_update_is_the_command_of_last_output_built_or_not(law: str) -> None:
    """The node sends update()'s u, u_raw, saturated and u_inputs, and last_output (built on demand, for a recorded
    state) is that sample's output, also across a retune half-way (the old law's output handed over)."""
    from hdd_controller_pkg.controllers import retuned

    values = {"controller_type": law, "reference.target": 2e-6, "u_max": 0.05}
    if law == "benchmark_baseline":
        values = {"controller_type": law}
    full, lean = make_controller(values), make_controller(values)
    ys = [1e-6 * math.sin(0.01 * k) for k in range(120)]
    saturated = 0
    for k, y in enumerate(ys):
        if k == 60:
            changed = {**values, "pd.kp": 2e7, "rise.ks": 900.0}
            full, lean = retuned(full, changed), retuned(lean, changed)
        command = full.update(k, y)
        out = full.last_output
        assert out is not None
        u, u_raw, sat, u_inputs = lean.update(k, y)
        assert (u, u_raw, sat, u_inputs) == (out.u, out.u_raw, out.saturated, out.u_inputs) == command
        if k % 7 == 0:  # the recorder does not take every sample in this test: some outputs are never built
            assert lean.last_output == out
        assert lean.update(k, y) == (u, u_raw, sat, u_inputs)  # a repeated sample: same command, state untouched
        saturated += sat
    assert lean.last_output == full.last_output
    assert np.array_equal(lean.state, full.state)
    if law != "benchmark_baseline":
        assert saturated > 0  # the limit was reached: the flag is compared both ways
    with pytest.raises(ValueError, match="out of order"):
        lean.update(200, 0.0)
