"""Stability margins (hdd_tools.analysis.margins) against cases worked by hand and independent computations:
closed forms (pure mass + PD, continuous; integrator + P and pure mass + PD, sampled), the real controller and
plant code, scipy's ZOH, and simulations of the linear loop (unstable iff a closed-loop pole is outside)."""
from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy import signal

from hdd_controller_pkg.controllers import make_controller
from hdd_controller_pkg.parameters import defaults as controller_defaults
from hdd_plant_pkg.parameters import defaults as plant_defaults
from hdd_plant_pkg.factory import make_plant
from hdd_tools.analysis import margins

TE = 5e-5


def pd_values(kp: float, kd: float, cutoff: float = 0.0) -> dict[str, object]:
    return {**controller_defaults(), "controller_type": "pd", "pd.kp": kp, "pd.kd": kd,
            "derivative_cutoff_hz": cutoff}


def rise_values(scale: float = 1.0, cutoff: float = 0.0) -> dict[str, object]:
    v = controller_defaults()
    return {**v, "controller_type": "rise_nn", "rise.ks": (1850.0 + 1) * scale - 1, "rise.beta1": 0.0,
            "nn.enabled": False, "derivative_cutoff_hz": cutoff, "reference.target": 0.0, "u_max": 1e12}


def test_pure_mass_pd_continuous_closed_form():
    # L = (kp + kd s) / (M s^2): |L(jw)| = 1 at w^2 = (kd^2 + sqrt(kd^4 + 4 M^2 kp^2)) / (2 M^2),
    # phase = -180 + atan(kd w / kp): PM = atan(kd w / kp), no -180 crossing (GM infinite), delay margin PM / w.
    mass, kp, kd = 2.0, 2e7, 1e3
    loop = margins.open_loop(margins.presliding_plant(mass, 0.0, 0.0, 0.0),
                             margins.controller_tf(pd_values(kp, kd), None))
    m = margins.loop_margins(loop)
    w = math.sqrt((kd**2 + math.sqrt(kd**4 + 4 * mass**2 * kp**2)) / (2 * mass**2))
    pm = math.degrees(math.atan(kd * w / kp))
    assert m.crossover_hz == pytest.approx(w / (2 * math.pi), rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert m.delay_margin_s == pytest.approx(math.radians(pm) / w, rel=1e-6)
    assert math.isinf(m.gain_margin) and m.lower_gain_margin == 0.0
    # Closed loop M s^2 + kd s + kp: poles by the quadratic formula.
    disc = complex(kd**2 - 4 * mass * kp) ** 0.5
    assert sorted(m.poles, key=lambda p: p.imag) == pytest.approx(
        sorted([(-kd + disc) / (2 * mass), (-kd - disc) / (2 * mass)], key=lambda p: p.imag), rel=1e-9)
    assert m.stable and m.sample_time is None


@pytest.mark.parametrize("kp", [1e3, 1.5e4, 3.9e4])
def test_sampled_integrator_with_p_closed_form(kp):
    # ZOH of 1/s is Te/(z-1); with u = kp e: L = kp Te / (z - 1), closed-loop pole 1 - kp Te (stable iff kp Te < 2).
    # -180 deg at z = -1 where |L| = kp Te / 2: GM = 2 / (kp Te). |L| = 1 at |e^{jwTe} - 1| = kp Te, i.e.
    # w Te = 2 asin(kp Te / 2), phase -(90 deg + w Te / 2): PM = 90 deg - asin(kp Te / 2) (in rad).
    loop = margins.open_loop(control.tf([1.0], [1.0, 0.0]), margins.controller_tf(pd_values(kp, 0.0), TE))
    m = margins.loop_margins(loop)
    g = kp * TE
    assert m.gain_margin == pytest.approx(2 / g, rel=1e-6)
    theta = 2 * math.asin(g / 2)
    assert m.crossover_hz == pytest.approx(theta / TE / (2 * math.pi), rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(90 - math.degrees(math.asin(g / 2)), rel=1e-6)
    assert m.delay_margin_s == pytest.approx(math.radians(m.phase_margin_deg) / (theta / TE), rel=1e-6)
    assert m.poles == pytest.approx([1 - g], abs=1e-12)
    assert m.stable == (g < 2)


def test_sampled_pure_mass_pd_closed_form():
    # Hand: ZOH of 1/(M s^2) is Te^2 (z + 1) / (2 M (z - 1)^2); C(z) = kp + kd (z - 1) / (Te z) (unfiltered
    # backward difference). Closed loop: 2 M Te z (z - 1)^2 + Te^2 (z + 1) (kp Te z + kd (z - 1)) = 0.
    mass, kp, kd = 1.0, 2e7, 1e3
    plant = margins.presliding_plant(mass, 0.0, 0.0, 0.0)
    loop = margins.open_loop(plant, margins.controller_tf(pd_values(kp, kd), TE))
    zoh = control.c2d(plant, TE, "zoh")
    num, den = zoh.num[0][0], zoh.den[0][0]
    assert num / den[0] == pytest.approx(np.array([1.0, 1.0]) * TE**2 / (2 * mass), rel=1e-9)
    assert den / den[0] == pytest.approx([1.0, -2.0, 1.0], abs=1e-12)
    z2 = np.polymul([1.0, 1.0], [kp * TE + kd, -kd])
    char = np.polyadd(2 * mass * TE * np.polymul([1.0, 0.0], [1.0, -2.0, 1.0]), TE**2 * z2)
    hand = np.sort_complex(np.roots(char))
    m = margins.loop_margins(loop)
    assert np.sort_complex(np.array(m.poles)) == pytest.approx(hand, abs=1e-7)
    # Gain margin by definition: at k = GM a closed-loop pole is on the unit circle.
    scaled = margins.loop_margins(loop * m.gain_margin)
    assert scaled.pole_radius == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("values", [rise_values(), rise_values(cutoff=3000.0), pd_values(2e7, 1e3),
                                    pd_values(1.4e7, 6.9e3, cutoff=3000.0)], ids=["rise", "rise_f", "pd", "pd_f"])
def test_controller_tf_is_the_controller_code(values):
    # The real controller, fed y_k (y_0 = 0, reference 0, so e1 = -y and e2_0 = 0), gives u_k = C(z) e1 exactly.
    rng = np.random.default_rng(3)
    y = np.concatenate([[0.0], rng.normal(0.0, 1e-8, 300)])
    ctrl = make_controller({**values, "reference.target": 0.0, "u_max": 1e12})
    u = np.array([ctrl.update(k, float(yk)).u_raw for k, yk in enumerate(y)])
    c = margins.controller_tf(values, TE)
    expected = signal.lfilter(c.num[0][0], c.den[0][0], -y)
    assert u == pytest.approx(expected, rel=1e-7, abs=1e-9 * np.max(np.abs(expected)))


@pytest.mark.skipif("pid" not in margins.LINEAR_CONTROLLERS, reason="this controller package has no pid type yet")
@pytest.mark.parametrize("cutoff", [0.0, 3000.0])
def test_pid_tf_is_the_controller_code(cutoff):
    values = {**controller_defaults(), "controller_type": "pid", "pid.kp": 2e7, "pid.ki": 2e9, "pid.kd": 1e3,
              "derivative_cutoff_hz": cutoff}
    test_controller_tf_is_the_controller_code(values)


def test_presliding_plant_is_the_plant_for_small_moves():
    # The nonlinear VCM + LuGre plant (RK4) driven by small held commands follows the ZOH of the presliding
    # spring + damper (scipy's ZOH, independent of python-control): the LuGre term s0 |v| z / g is ~s0 z / fs
    # ~ 1e-4 of z' here.
    values = {**plant_defaults(), "noise.std": 0.0, "substeps": 16}
    plant = make_plant(values)
    p = margins.plant_of(values)
    a, b, c, d, _ = signal.cont2discrete(signal.tf2ss(p.num[0][0], p.den[0][0]), TE, method="zoh")
    rng = np.random.default_rng(5)
    u = rng.normal(0.0, 1e-4, 400)
    x = np.zeros((a.shape[0], 1))
    q_lin, q = [], []
    for uk in u:
        q_lin.append(float((c @ x)[0, 0]))
        plant.measure(plant.k)
        q.append(plant.last_sample.q)
        plant.advance(float(uk))
        x = a @ x + b * uk
    q_lin, q = np.array(q_lin), np.array(q)
    assert np.max(np.abs(q - q_lin)) < 1e-3 * np.max(np.abs(q_lin))


def _simulate_linear_loop(controller_values: dict[str, object], plant_values: dict[str, object],
                          samples: int) -> np.ndarray:
    # The real controller on the exact ZOH of the presliding plant (scipy), head started 1 nm off the reference.
    p = margins.plant_of(plant_values)
    a, b, c, _d, _ = signal.cont2discrete(signal.tf2ss(p.num[0][0], p.den[0][0]), TE, method="zoh")
    x = np.linalg.lstsq(c, np.array([[1e-9]]), rcond=None)[0]
    ctrl = make_controller(controller_values)
    y = np.empty(samples)
    for k in range(samples):
        y[k] = float((c @ x)[0, 0])
        if not abs(y[k]) < 1.0:
            return y[: k + 1]
        x = a @ x + b * ctrl.update(k, y[k]).u_raw
    return y


@pytest.mark.parametrize("controller, scale", [("rise_nn", 0.1), ("rise_nn", 0.5), ("rise_nn", 1.0),
                                               ("rise_nn", 5.0), ("rise_nn", 40.0), ("pd", 1.0), ("pd", 30.0)])
def test_unstable_iff_a_pole_is_outside_by_simulation(controller, scale):
    plant_values = plant_defaults()
    if controller == "pd":
        values = {**pd_values(2e7 * scale, 1e3 * scale), "reference.target": 0.0, "u_max": 1e12}
    else:
        values = rise_values(scale)
    m = margins.config_margins(plant_values, values, [TE])[0]
    assert abs(m.pole_radius - 1.0) > 2e-3, "choose gains away from the stability boundary"
    y = _simulate_linear_loop(values, plant_values, 6000)
    quarter = max(1, y.size // 4)
    grows = not np.isfinite(y[-1]) or abs(y[-1]) >= 1.0 or np.max(np.abs(y[-quarter:])) > 10 * np.max(
        np.abs(y[:quarter]))
    assert grows == (not m.stable), (m.pole_radius, np.max(np.abs(y[-quarter:])))
    # The verdicts of the margins agree with the poles: a stable loop has GM > 1 and (if any) a lower GM < 1.
    if m.stable:
        assert m.gain_margin > 1 and m.lower_gain_margin < 1 and m.phase_margin_deg > 0


def test_rise_lower_gain_margin_is_where_a_pole_crosses():
    m = margins.config_margins(plant_defaults(), rise_values(), [TE])[0]
    assert 0 < m.lower_gain_margin < 1 < m.gain_margin
    for k, stable in ((m.lower_gain_margin * 0.98, False), (m.lower_gain_margin * 1.02, True),
                      (m.gain_margin * 0.98, True), (m.gain_margin * 1.02, False)):
        assert margins.config_margins(plant_defaults(), rise_values(k), [TE])[0].stable == stable, k


def test_cli_and_bad_input(capsys):
    assert margins.main(["--scenario", "step", "--controller", "rise_nn"]) == 0
    out = capsys.readouterr().out
    assert "| step | rise_nn | Te = 50 us |" in out and "| step | rise_nn | Te = 5 us |" in out
    assert "beta1" in out  # says what the linearisation leaves out
    assert margins.main(["--scenario", "step", "-p", "rise.ks:=-1.0"]) == 1
    assert "rise.ks" in capsys.readouterr().err
    with pytest.raises(margins.MarginsError):
        margins.controller_tf({**controller_defaults(), "controller_type": "bang_bang"}, TE)
