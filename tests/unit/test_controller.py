"""hdd_controller_pkg: reference, derivative filter, RISE, NN, PD, controllers, parameters."""

import math

import numpy as np
import pytest

from hdd_controller_pkg.controllers import PdController, RiseNnController, make_controller
from hdd_controller_pkg.derivative import FilteredDifference
from hdd_controller_pkg.nn import NnFeedforward, RbfNetwork, grid_centres
from hdd_controller_pkg.parameters import defaults, nn_scales, table1_gains, validate_values
from hdd_controller_pkg.pd import PdFeedback
from hdd_controller_pkg.reference import Reference
from hdd_controller_pkg.rise import RiseFeedback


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
    rise = RiseFeedback(5e-5, ks=1850.0, alpha2=1500.0, beta1=1.0)
    mu = [rise.update(e2) for e2 in (1e-3, 2e-3, -1e-3, 0.5e-3)]
    # I1 = 5e-5*(1851*1500*1e-3 + 1) = 0.138875;  mu1 = 1851*(2e-3 - 1e-3) + I1 = 1.989875
    # I2 = I1 + 5e-5*(1851*1500*2e-3 + 1) = 0.416575;  mu2 = 1851*(-2e-3) + I2 = -3.285425
    # I3 = I2 + 5e-5*(-1851*1500*1e-3 - 1) = 0.2777;  mu3 = 1851*(-0.5e-3) + I3 = -0.6478
    assert mu == pytest.approx([0.0, 1.989875, -3.285425, -0.6478], rel=1e-12, abs=1e-15)


def test_rise_reseed_is_bumpless() -> None:
    rise = RiseFeedback(5e-5, 1850.0, 1500.0, 1.0)
    rise.reseed(0.7, 2e-4)  # before the first sample
    assert rise.update(2e-4) == pytest.approx(0.7)
    rise.reseed(-1.2, 5e-4)  # mid-run, e2_0 kept
    assert rise.e2_initial == 2e-4
    assert rise.update(5e-4) == pytest.approx(-1.2)


def test_rbf_values_at_known_points() -> None:
    centres = grid_centres(3, 1.0)
    assert centres.shape == (27, 3) and centres[0].tolist() == [-1.0, -1.0, -1.0]
    net = RbfNetwork(centres, 0.5)
    sigma = net.features((0.0, 0.0, 0.0))
    assert sigma.shape == (28,) and sigma[0] == 1.0
    assert sigma[1 + 13] == 1.0  # centre (0, 0, 0)
    assert sigma[1] == pytest.approx(math.exp(-3.0 / (2 * 0.25)))  # corner, ||x-c||^2 = 3
    assert net.features((1.0, 0.0, 0.0))[1 + 22] == 1.0  # centre (1, 0, 0) is index 22


def test_nn_update_hand_worked() -> None:
    net = RbfNetwork(np.zeros((1, 3)), 1.0)
    nn = NnFeedforward(net, sample_time=1e-3, gain=10.0, kappa=0.5, scales=(1e-6, 1e-3, 1.0))
    r = math.exp(-0.5)  # x = (1e-6/1e-6, 0, 0) -> ||x - 0||^2 = 1, 2 w^2 = 2
    assert nn.update(1e-6, 0.0, 0.0, 2.0) == 0.0  # F_hat_0 = 0
    # W1 = Te K (sigma e2 - kappa W0) = 0.01 * 2 * [1, r];  F_hat_1 = F_hat_0 + Te W0.sigma = 0
    assert nn.weights.tolist() == pytest.approx([0.02, 0.02 * r])
    assert nn.update(1e-6, 0.0, 0.0, 0.0) == 0.0
    # F_hat_2 = Te W1.sigma = 1e-3 (0.02 + 0.02 r^2);  W2 = W1 (1 - Te K kappa) = 0.995 W1
    assert nn.output == pytest.approx(1e-3 * (0.02 + 0.02 * r * r))
    assert nn.weights.tolist() == pytest.approx([0.0199, 0.0199 * r])


def test_pd_hand_worked_and_saturation() -> None:
    assert PdFeedback(2e7, 1e3).update(1e-7, 1e-4) == pytest.approx(2.1)
    ctrl = make_controller({"controller_type": "pd"})
    assert isinstance(ctrl, PdController)
    first = ctrl.update(0, 0.0)  # e1 = 1 um -> Kp e1 = 20 V
    assert (first.u_raw, first.u, first.saturated) == (pytest.approx(20.0), 3.0, True)
    assert first.weights == () and first.e2 == 0.0
    ctrl = make_controller({"controller_type": "pd"})
    ctrl.update(0, 1e-6)
    out = ctrl.update(1, 1.05e-6)  # e1 = -5e-8 -> -1 V; e1' = -(5e-8/5e-5) = -1e-3 -> -1 V
    assert out.u == pytest.approx(-2.0) and not out.saturated
    assert ctrl.update(2, 1.05e-6).u == pytest.approx(-1.0)


def test_rise_nn_controller_first_samples() -> None:
    ctrl = make_controller({})
    assert isinstance(ctrl, RiseNnController)
    out0 = ctrl.update(0, 0.0)
    assert out0.mu == 0.0 and out0.u == 0.0 and out0.nn_output == 0.0
    assert out0.e2 == pytest.approx(1500.0 * 1e-6)  # e1' = 0 at k = 0
    assert len(out0.weights) == 28 and out0.weight_norm == 0.0
    out1 = ctrl.update(1, 0.0)
    # mu1 = I1 = Te ((ks+1) a2 e2 + b1) with e2 = 1.5e-3
    assert out1.mu == pytest.approx(5e-5 * (1851 * 1500 * 1.5e-3 + 1.0))
    assert ctrl.update(1, 0.0) is out1  # repeated sample: same answer, no state change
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
    ctrl = make_controller({"reference.type": "sine"})
    assert isinstance(ctrl, RiseNnController)
    held = []
    for k in range(60):
        out = ctrl.update(k, 1e-7 * math.sin(k))
        w_k = ctrl.nn.last_weights
        assert out.weights == tuple(w_k.tolist()) and all(type(v) is float for v in out.weights)
        assert out.weight_norm == math.sqrt(float(w_k @ w_k))
        assert ctrl.nn.weights is not w_k  # W_{k+1} is a new array
        held.append((w_k, w_k.copy()))
    assert any(a.any() for a, _ in held)
    assert all(a.tobytes() == b.tobytes() for a, b in held)
    off = make_controller({"nn.enabled": False})
    outs = [off.update(k, 0.0) for k in range(3)]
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
