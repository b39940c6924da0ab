"""Parameters of the controller node (flat ROS-style names, SI units).

Defaults are the paper's Table 1 step row; :func:`table1_gains` gives either row.
``derivative_cutoff_hz`` (not in the paper) is the low-pass on the backward difference of y,
see derivative.py; its default and the NN defaults are justified in nn.py and below.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from hdd_common.display import DISPLAY_RATE
from hdd_common.loop_supervision import AUTOSTART
from hdd_common.param_spec import ParamSpec, defaults_of, validate
from hdd_controller_pkg.anti_windup import ANTI_WINDUP_STRATEGIES
from hdd_controller_pkg.reference import REFERENCE_TYPES
from hdd_controller_pkg.excitation import EXCITATION_PARAMETERS, excitation_reasons
from hdd_controller_pkg.state_space import STATE_SPACE_PARAMETERS, state_space_reasons

CONTROLLER_TYPES = ("rise_nn", "pd", "pid", "benchmark_baseline", "state_space")  # the last two: HDD benchmark
# plant only (several commands per sample); state_space's matrices come from state_space.file (state_space.py)

# Derivative filter default: off (0). With the default noise (9.5e-11 m) a filter only adds
# phase lag: at 3 kHz the PD 5 % settling time grows from 7.5 to 8.1 ms and RISE-NN max|u| from
# 1.19 to 1.25 V. With the 1.34e-8 m noise reading use ~3000 Hz: it cuts the RISE-NN command
# noise roughly in half (max|u| 2.75 -> 1.59 V) with little lag at the ~700 Hz PD crossover.
DERIVATIVE_CUTOFF_HZ = 0.0

_TABLE1 = {
    "step": {"rise.alpha1": 1500.0, "rise.alpha2": 1500.0, "rise.ks": 1850.0, "rise.beta1": 1.0,
             "pd.kp": 2e7, "pd.kd": 1e3},
    "sine": {"rise.alpha1": 3000.0, "rise.alpha2": 2900.0, "rise.ks": 1850.0, "rise.beta1": 1.0,
             "pd.kp": 2e7, "pd.kd": 1e3},
}


def table1_gains(reference_type: str) -> dict[str, float]:
    """The paper's Table 1 gains for a 'step' or 'sine' reference (flat parameter names)."""
    if reference_type not in _TABLE1:
        raise ValueError(f"reference_type must be one of {', '.join(_TABLE1)}")
    return dict(_TABLE1[reference_type])


def _gain(name: str, description: str, unit: str = "") -> ParamSpec:
    return ParamSpec(name, _TABLE1["step"][name], description, unit, min=0.0)


# The seek (seek.py, seek_servo.py, docs/seek.md): PTOS far from the target, its linear zone inside the switching
# distance, then the track follower (controller_type) once the error is inside the settle window. The defaults
# suit the paper's plant (M = 1, u_max = 3 V, LuGre fc = 1 N): tuned and measured in docs/seek.md.
SEEK_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("seek.track_pitch", 254e-9, "track pitch: track n is at n * seek.track_pitch", "m",
              min=0.0, min_exclusive=True),
    ParamSpec("seek.max_track", 10000, "goals beyond +-seek.max_track tracks are refused (the stroke)", "", min=0),
    ParamSpec("seek.switching_distance", 508e-9, "PTOS: |error| below which the command is linear feedback "
              "(settle mode); k1 = u_max / switching_distance", "m", min=0.0, min_exclusive=True),
    ParamSpec("seek.discount_factor", 0.8, "PTOS acceleration discount factor alpha (1 = bang-bang)", "",
              min=0.0, max=1.0, min_exclusive=True),
    ParamSpec("seek.acceleration_gain", 1.0, "PTOS model: plant acceleration per volt b (1 / M)", "m/(s^2 V)",
              min=0.0, min_exclusive=True),
    ParamSpec("seek.velocity_limit", 0.05, "PTOS: limit of the demanded velocity", "m/s", min=0.0,
              min_exclusive=True),
    ParamSpec("seek.settle_window", 254e-9, "|error| at which the track follower takes over (bumpless)", "m",
              min=0.0, min_exclusive=True),
    ParamSpec("seek.settle_dwell", 1e-3, "a seek has settled once |error| stays within 10 % of the track pitch "
              "for this long after the switch", "s", min=0.0, min_exclusive=True),
    ParamSpec("seek.timeout", 0.2, "a seek not settled this long after its goal ends unsettled", "s",
              min=0.0, min_exclusive=True),
)

PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("controller_type", "rise_nn", "control law", choices=CONTROLLER_TYPES),
    ParamSpec("sample_time", 5e-5, "controller sample time Te (must equal the plant's)", "s",
              min=0.0, min_exclusive=True, read_only=True),
    ParamSpec("u_max", 3.0, "command saturation |u| <= u_max", "V", min=0.0, min_exclusive=True),
    ParamSpec("derivative_cutoff_hz", DERIVATIVE_CUTOFF_HZ,
              "low-pass cutoff of the measured-velocity estimate (0 = unfiltered)", "Hz", min=0.0),
    ParamSpec("reference.type", "step", "desired trajectory", choices=REFERENCE_TYPES),
    ParamSpec("reference.target", 1e-6, "step target", "m"),
    ParamSpec("reference.step_time", 0.0, "step time", "s", min=0.0),
    ParamSpec("reference.amplitude", 2e-6, "sine amplitude", "m"),
    ParamSpec("reference.frequency", 100.0, "sine frequency", "Hz", min=0.0),
    _gain("rise.alpha1", "RISE alpha1 (e2 = e1' + alpha1 e1)", "1/s"),
    _gain("rise.alpha2", "RISE alpha2", "1/s"),
    _gain("rise.ks", "RISE ks", "V s/m"),
    _gain("rise.beta1", "RISE beta1 (sign term)", "V"),
    ParamSpec("pid.kp", 2e7, "PID proportional gain", "V/m", min=0.0),
    ParamSpec("pid.ki", 2e9, "PID integral gain (I_{k+1} = I_k + Te Ki e1)", "V/(m s)", min=0.0),
    ParamSpec("pid.kd", 1e3, "PID derivative gain (on the filtered velocity estimate)", "V s/m", min=0.0),
    ParamSpec("pid.kff", 0.0, "PID acceleration feed-forward (u += Kff qd'')", "V s^2/m", min=0.0),
    ParamSpec("anti_windup.strategy", "none", "anti-windup of the integral (RISE and PID); none is the paper's",
              choices=ANTI_WINDUP_STRATEGIES),
    ParamSpec("anti_windup.tracking_time_constant", 1e-3, "back_calculation: tracking time constant Tt", "s",
              min=0.0, min_exclusive=True),
    ParamSpec("anti_windup.integral_min", -3.0, "clamp: lower limit of the integral", "V"),
    ParamSpec("anti_windup.integral_max", 3.0, "clamp: upper limit of the integral", "V"),
    ParamSpec("nn.enabled", True, "add the NN feedforward to the RISE command"),
    ParamSpec("nn.K", 5e6, "NN adaptation gain K (K = K I)", "", min=0.0),
    ParamSpec("nn.kappa", 1e-4, "NN sigma-modification leakage kappa", "", min=0.0),
    ParamSpec("nn.neurons", 3, "RBF centres per input axis (grid of neurons^3)", "", min=1,
              max=9),
    ParamSpec("nn.span", 1.0, "RBF grid half-width in normalised input units", "", min=0.0,
              min_exclusive=True),
    ParamSpec("nn.width", 0.5, "RBF width w in normalised input units", "", min=0.0,
              min_exclusive=True),
    ParamSpec("nn.scale_position", 0.0, "NN input scale of qd (0 = from the reference)", "m",
              min=0.0),
    ParamSpec("nn.scale_velocity", 0.0, "NN input scale of qd' (0 = from the reference)", "m/s",
              min=0.0),
    ParamSpec("nn.scale_acceleration", 0.0, "NN input scale of qd'' (0 = from the reference)",
              "m/s^2", min=0.0),
    _gain("pd.kp", "PD proportional gain", "V/m"),
    _gain("pd.kd", "PD derivative gain", "V s/m"),
    ParamSpec("bumpless_time_constant", 1e-3, "after a switch of controller_type, time constant with which the "
              "new law's offset from the last command decays (RISE absorbs it in its integral instead)", "s",
              min=0.0, min_exclusive=True),
    *SEEK_PARAMETERS,
    *STATE_SPACE_PARAMETERS,
    *EXCITATION_PARAMETERS,
)


# Node-only parameters (the loop's plumbing, not the control law).
NODE_PARAMETERS = (
    ParamSpec("wait_for_recorder", False, "before answering sample 0, wait until a recorder subscribes to the "
              "command and controller-state topics", read_only=True),
    ParamSpec("executor", "events", "rclpy executor", choices=("events", "single_threaded"), read_only=True),
    # Rogue measurement publishers (docs/security.md): the controller trusts the first plant it sees alone.
    ParamSpec("fault.plant_action", "stop", "what the controller does when a second publisher of /hdd/measurement "
              "appears or the trusted one is replaced (the law is not updated from then on): stop (exit, the plant "
              "then applies its own safe action), or hold: answer every measurement with the last command computed "
              "before the detection until the first plant is alone again",
              choices=("stop", "hold"), read_only=True),
    ParamSpec("seek_action", True, "serve the Seek action on /hdd/seek (docs/seek.md); false: no companion node "
              "_hdd_seek, the law alone", read_only=True),
    DISPLAY_RATE,  # the live view's source (hdd_common.display)
    AUTOSTART,  # configure and activate at start-up (hdd_common.ros.managed_node)
)


def _consistency(values: Mapping[str, object]) -> list[str]:
    reasons = []
    if values["reference.type"] == "sine" and values["reference.frequency"] == 0:
        reasons.append("reference.frequency: must be > 0 for reference.type 'sine'")
    # The sampled leakage multiplies W by (1 - Te K kappa) each sample: it must stay in (0, 1],
    # otherwise W oscillates and diverges (seen at Te K kappa = 2.5).
    leak = float(values["sample_time"]) * float(values["nn.K"]) * float(values["nn.kappa"])  # type: ignore[arg-type]
    if leak >= 1.0:
        reasons.append(f"nn.kappa: sample_time*nn.K*nn.kappa = {leak:g} must be < 1 "
                       "(sampled weight leakage unstable)")
    i_min, i_max = float(values["anti_windup.integral_min"]), float(values["anti_windup.integral_max"])  # type: ignore[arg-type]
    if not i_min <= i_max:
        reasons.append(f"anti_windup.integral_min: {i_min:g} must be <= anti_windup.integral_max {i_max:g}")
    window, distance = float(values["seek.settle_window"]), float(values["seek.switching_distance"])  # type: ignore[arg-type]
    if window > distance:
        reasons.append(f"seek.settle_window: {window:g} must be <= seek.switching_distance {distance:g}")
    return reasons


CHECKS = (_consistency, state_space_reasons, excitation_reasons)


def defaults() -> dict[str, object]:
    """Flat dict of default controller parameter values."""
    return defaults_of(PARAMETERS)


def validate_values(values: Mapping[str, object]) -> list[str]:
    """Reasons why ``values`` (a partial or full flat dict) is not acceptable."""
    return validate(PARAMETERS, values, CHECKS)


def nn_scales(values: Mapping[str, object]) -> tuple[float, float, float]:
    """NN input scales: explicit ones, else amplitude, amplitude*w, amplitude*w^2 of the reference
    (amplitude = target for a step; 1 um and 100 Hz when those are zero, so never 0)."""
    if values["reference.type"] == "sine":
        amplitude = abs(float(values["reference.amplitude"]))  # type: ignore[arg-type]
    else:
        amplitude = abs(float(values["reference.target"]))  # type: ignore[arg-type]
    amplitude = amplitude or 1e-6
    w = 2.0 * math.pi * (float(values["reference.frequency"]) or 100.0)  # type: ignore[arg-type]
    derived = (amplitude, amplitude * w, amplitude * w * w)
    names = ("nn.scale_position", "nn.scale_velocity", "nn.scale_acceleration")
    return tuple(
        float(values[n]) or d for n, d in zip(names, derived)  # type: ignore[arg-type]
    )

