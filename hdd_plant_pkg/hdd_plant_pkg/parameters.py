"""Parameters of the VCM plant (flat ROS-style names, SI units).

Measurement noise default (``noise.std`` = 9.49e-11 m)
------------------------------------------------------
The paper's "variance 9e-9 (m)^2" would be a std of 95 um for a 1 um step, which no controller
could follow. Two readings were simulated (in-process, Te = 50 us, 1 um step, 20 ms, unfiltered
derivative, Table 1 step gains):

* variance 9e-9 um^2 -> std = sqrt(9e-9) um = 9.49e-11 m (0.01 % of the step):
  PD 62.7 % overshoot, max|u| 3 V (saturated); RISE-NN 1.7 % overshoot, max|u| 1.19 V, E = 68.6.
* Simulink band-limited white noise of power 9e-9 um^2 at Te -> variance 9e-9/Te um^2 ->
  std = 1.34e-8 m (1.3 % of the step): PD unchanged in shape but E = 480; RISE-NN max|u| 2.75 V
  (1.59 V with a 3 kHz derivative filter) and E = 239: the difference of a 13 nm noise over
  50 us is 0.4 mm/s, which (ks+1) = 1851 turns into ~0.7 V of command noise, several times the
  0.095 V the loop needs to hold the head against the bristle stiffness.

Default = the first reading: it keeps the command physically sensible (dominated by the control
task, not by amplified noise), it is the paper's own word ("variance") with only the unit
corrected, and it is the one consistent with the paper's RISE-NN max|u| = 1.07 V and low energy
(Table 2). The level stays a parameter: ``NOISE_STD_POWER_READING`` gives the other reading
(then set the controller's ``derivative_cutoff_hz`` to ~3000), 0 disables the noise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from hdd_common.display import DISPLAY_RATE
from hdd_common.loop_supervision import AUTOSTART
from hdd_common.param_spec import ParamSpec, defaults_of, validate
from hdd_plant_pkg.benchmark import parameters as benchmark_parameters
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME as BENCHMARK_SAMPLE_TIME
from hdd_plant_pkg.disturbances import INPUT_KINDS

PLANT_MODELS = ("lugre_vcm", "hdd_benchmark")
"""lugre_vcm: the paper's VCM with LuGre friction (the parameters above the benchmark.* ones);
hdd_benchmark: the IEEJ/NSS HDD benchmark's discrete LTI plant (docs/hdd-benchmark.md), its benchmark.* parameters.
The benchmark's run length is num_samples (220 per revolution), so benchmark.revolutions is not a plant parameter."""
BENCHMARK_RUN_LENGTH_PARAMETER = "benchmark.revolutions"
COMMAND_UNITS = {"lugre_vcm": "V", "hdd_benchmark": "A"}
"""The unit of the command u each plant takes: the VCM's voltage, the benchmark's current (benchmark/model.py)."""

NOISE_STD_VARIANCE_READING = math.sqrt(9e-9) * 1e-6  # variance 9e-9 um^2 -> 9.49e-11 m
NOISE_STD_POWER_READING = math.sqrt(9e-9 / 5e-5) * 1e-6  # power 9e-9 um^2 at Te=50us -> 1.34e-8 m

PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("plant_model", "lugre_vcm", "plant: the paper's LuGre VCM or the IEEJ/NSS HDD benchmark "
              "(then sample_time must be the benchmark's Ts)", "", choices=PLANT_MODELS, read_only=True),
    ParamSpec("sample_time", 5e-5, "lock-step sample time Te", "s", min=0.0, min_exclusive=True,
              read_only=True),
    ParamSpec("substeps", 4, "RK4 sub-steps per sample", "", min=1, max=10000),
    ParamSpec("num_samples", 400, "run length in samples (400 = 20 ms at 50 us)", "", min=1),
    ParamSpec("inertia", 1.0, "nominal inertia M (normalised)", "kg", min=0.0, min_exclusive=True),
    ParamSpec("inertia_error", 0.0, "relative inertia error: true M = inertia*(1+error)", "",
              min=-1.0, max=100.0, min_exclusive=True),
    ParamSpec("lugre.sigma0", 1e5, "LuGre bristle stiffness", "N/m", min=0.0, min_exclusive=True),
    ParamSpec("lugre.sigma1", math.sqrt(1e5), "LuGre micro-damping", "N s/m", min=0.0),
    ParamSpec("lugre.sigma2", 0.4, "LuGre viscous coefficient", "N s/m", min=0.0),
    ParamSpec("lugre.fs", 1.5, "LuGre stiction force", "N", min=0.0, min_exclusive=True),
    ParamSpec("lugre.fc", 1.0, "LuGre Coulomb force", "N", min=0.0, min_exclusive=True),
    ParamSpec("lugre.vs", 1e-3, "LuGre Stribeck velocity", "m/s", min=0.0, min_exclusive=True),
    ParamSpec("friction_ripple.amplitude", 0.0, "position-dependent friction ripple a: the LuGre force times "
              "1 + a sin(2 pi q / friction_ripple.wavelength) (0: none, the paper's plant; < 1 keeps it dissipative)", "",
              min=0.0, max=0.99),
    ParamSpec("friction_ripple.wavelength", 1e-5, "period in position of the friction ripple", "m", min=0.0,
              min_exclusive=True),
    ParamSpec("u_max", 3.0, "actuator limit |u| <= u_max", "V", min=0.0, min_exclusive=True),
    ParamSpec("noise.std", NOISE_STD_VARIANCE_READING, "measurement noise standard deviation", "m",
              min=0.0),
    ParamSpec("noise.seed", 1, "seed of the PCG64 noise generator", "", min=0),
    ParamSpec("input_disturbance.kind", "none", "input disturbance shape", "",
              choices=INPUT_KINDS),
    ParamSpec("input_disturbance.amplitude", 0.0, "input disturbance amplitude", "V"),
    ParamSpec("input_disturbance.start_time", 0.0, "input disturbance start (step/sine)", "s",
              min=0.0),
    ParamSpec("input_disturbance.frequency", 0.0, "input disturbance frequency (sine)", "Hz",
              min=0.0),
    ParamSpec("output_disturbance.amplitude", 0.0, "output pulse amplitude", "m"),
    ParamSpec("output_disturbance.time", 40e-3, "output pulse start", "s", min=0.0),
    ParamSpec("output_disturbance.width", 0.25e-3, "output pulse width", "s", min=0.0),
    *(spec for spec in benchmark_parameters.PARAMETERS if spec.name != BENCHMARK_RUN_LENGTH_PARAMETER),
)


# Node-only parameters (the loop's plumbing, not the plant's physics).
NODE_PARAMETERS = (
    ParamSpec("command_timeout", 5.0, "wall time to wait for the command of a sample before failing",
                         "s", min=0.0, min_exclusive=True),
    ParamSpec("wait_for_recorder", False, "before sample 0, wait until a recorder subscribes to every "
                         "topic the plant publishes"),
    ParamSpec("startup_timeout", 30.0, "wall time to wait for the controller (and recorder) to appear",
                         "s", min=0.0, min_exclusive=True),
    ParamSpec("executor", "events", "rclpy executor", choices=("events", "single_threaded"), read_only=True),
    # Fault handling (docs/faults.md).
    ParamSpec("fault.safe_action", "hold", "what the plant applies when the controller is silent for "
              "command_timeout or sends a refused command: hold the last good command, zero it, or stop the run",
              choices=("hold", "zero", "stop")),
    ParamSpec("fault.step_period", 0.01, "while in fault (hold/zero): wall time per sample advanced with the "
              "safe command; the new measurement lets a restarted controller pick up", "s",
              min=0.0, min_exclusive=True),
    ParamSpec("fault.recovery_timeout", 10.0, "while in fault (hold/zero): wall time to wait for a controller "
              "to answer again before stopping the run", "s", min=0.0, min_exclusive=True),
    # Rogue commanders (docs/security.md): the plant trusts the first publisher of /hdd/command it sees alone.
    ParamSpec("fault.commander_action", "stop", "what the plant does when a second publisher of /hdd/command appears "
              "or the trusted one is replaced (no command is applied from then on, since messages cannot be told "
              "apart by sender): stop the run, or hold the last command applied before the detection while the "
              "other publisher is there, and trust the first commander again once it is alone",
              choices=("stop", "hold")),
    ParamSpec("fault.accept_restarted_commander", True, "a new commander that appears after the trusted one was "
              "silent for command_timeout (a restarted controller) becomes the trusted one (reported as a fault "
              "event publisher_replaced, action accept); false: treat it as a rogue"),
    ParamSpec("fault.discovery_wait", 3.5, "multi-process: before sample 0, wall time from the plant's start-up "
              "during which it keeps looking for other publishers of /hdd/command; a participant already on the "
              "domain can take up to one DDS announcement period to be discovered (Fast DDS: 3 s, measured up to "
              "3.0 s here), and a rogue seen before sample 0 keeps the loop from starting", "s", min=0.0,
              max=60.0, read_only=True),
    ParamSpec("fault.command_limit", 10.0, "commands with |u| > fault.command_limit * u_max (or not finite) are "
              "refused", "", min=1.0),
    DISPLAY_RATE,  # the live view's source (hdd_common.display)
    AUTOSTART,  # configure and activate at start-up (hdd_common.ros.managed_node)
)


def _consistency(values: Mapping[str, object]) -> list[str]:
    reasons = []
    if values["lugre.fs"] < values["lugre.fc"]:  # type: ignore[operator]
        reasons.append("lugre.fs: stiction force must be >= lugre.fc (Coulomb force)")
    if values["input_disturbance.kind"] == "sine" and values["input_disturbance.frequency"] == 0:
        reasons.append("input_disturbance.frequency: must be > 0 for kind 'sine'")
    return reasons


def _benchmark_consistency(values: Mapping[str, object]) -> list[str]:
    reasons = [reason for check in benchmark_parameters.CHECKS for reason in check(values)]
    if values["plant_model"] == "hdd_benchmark" and values["sample_time"] != BENCHMARK_SAMPLE_TIME:
        reasons.append(f"sample_time: plant_model hdd_benchmark runs at the benchmark's Ts = "
                       f"{BENCHMARK_SAMPLE_TIME!r} s (7200 rpm, 220 sectors), got {values['sample_time']!r}")
    return reasons


CHECKS = (_consistency, _benchmark_consistency)


def defaults() -> dict[str, object]:
    """Flat dict of default plant parameter values."""
    return defaults_of(PARAMETERS)


def validate_values(values: Mapping[str, object]) -> list[str]:
    """Reasons why ``values`` (a partial or full flat dict) is not acceptable."""
    return validate(PARAMETERS, values, CHECKS)
