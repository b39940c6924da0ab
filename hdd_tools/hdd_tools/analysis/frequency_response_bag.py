"""The signals of a frequency-response run, read from its recorded bag: the excitation r, the plant's input
commands u, the law's error e and the measured position y, sample by sample, with the run's parameters.

The excitation is a pure function of the sample index and the controller's ``excitation.*`` parameters
(hdd_controller_pkg.excitation), which the bag's run information holds: it is rebuilt from them, and checked
against what the recorded fields imply, so a bag whose excitation was not the one its parameters say is refused:
  input point:  the law adds r to its command after the saturation, so r = u_raw - mu - nn_output on the
                ControllerState (u_raw - mu for the state-space laws, whose mu is the first command without r);
  error point:  the law subtracts r from the measurement it uses, so r = y (Measurement) - y (ControllerState).
"""
from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hdd_common.param_spec import ParamSpec
from hdd_common.topics import COMMAND, CONTROLLER_STATE, MEASUREMENT
from hdd_controller_pkg.excitation import Excitation
from hdd_tools.analysis.scorer import run_info
from hdd_tools.bag.reader import Bag, open_bag
from hdd_tools.bag.series import read_series
from hdd_tools.engine.run_config import CONTROLLER_SPECS, PLANT_SPECS

MULTIRATE_LAWS = ("benchmark_baseline", "state_space")  # laws whose mu is their first command (no NN term)
RECONSTRUCTION_TOLERANCE = 1e-9  # relative to the excitation's peak: the recorded fields are a sum or difference


class RecordingError(ValueError):
    """The bag is not a frequency-response run (no excitation, topics missing, samples not 0..n-1 in order), or
    its recorded excitation is not the one its parameters describe."""


@dataclass(frozen=True)
class LoopRecording:
    sample_time: float
    point: str  # "input" or "error"
    excitation: Excitation
    r: np.ndarray  # (n,) the excitation, rebuilt from the parameters [V, A or m]
    u: np.ndarray  # (n, m) the plant's input commands: u_inputs of a multirate law, else (n, 1) u [V or A]
    e: np.ndarray  # (n,) the law's error qd - y_used [m] (r included at the error point)
    y: np.ndarray  # (n,) the measured position [m]
    reconstruction_error: float  # max |r rebuilt - r implied by the recorded fields|
    plant: dict[str, object]  # every plant parameter of the run
    controller: dict[str, object]  # every controller parameter


def parameter_value(spec: ParamSpec, text: str) -> object:
    """A parameter's value from its run-info text (run_config.run_description: repr of numbers, strings as is)."""
    default = spec.default
    if isinstance(default, bool):
        return text == "True"
    if isinstance(default, int):
        return int(text)
    if isinstance(default, float):
        return float(text)
    return text


def run_parameters(info: Mapping[str, str], prefix: str, specs: Mapping[str, ParamSpec]) -> dict[str, object]:
    """The ``prefix``-ed parameters of a bag's run information, typed by their specs (missing ones: defaults)."""
    return {name: parameter_value(spec, info[prefix + name]) if prefix + name in info else spec.default
            for name, spec in specs.items()}


def read_loop(bag: Bag | str | os.PathLike[str], skip: int = 0) -> LoopRecording:
    """The recording of one excited run, from sample ``skip`` on (skip the loop's settling)."""
    opened = bag if isinstance(bag, Bag) else open_bag(bag)
    info = run_info(opened)
    plant = run_parameters(info, "plant.", PLANT_SPECS)
    controller = run_parameters(info, "controller.", CONTROLLER_SPECS)
    excitation = Excitation.from_values(controller)
    if not excitation.active:
        raise RecordingError("the run has no excitation (controller excitation.kind none or amplitude 0)")
    missing = [t for t in (CONTROLLER_STATE, MEASUREMENT, COMMAND) if t not in opened.topics]
    if missing:
        raise RecordingError(f"the bag has no {', '.join(missing)}")
    series = read_series(opened, [CONTROLLER_STATE, MEASUREMENT, COMMAND], fields={
        CONTROLLER_STATE: ("t", "sample", "y", "e1", "mu", "nn_output", "u_raw", "u"),
        MEASUREMENT: ("t", "sample", "y"), COMMAND: ("t", "sample", "u", "u_inputs")})
    state, meas, cmd = series[CONTROLLER_STATE], series[MEASUREMENT], series[COMMAND]
    n = len(state["sample"])
    for name, cols in ((CONTROLLER_STATE, state), (MEASUREMENT, meas), (COMMAND, cmd)):
        if not np.array_equal(cols["sample"], np.arange(n)):
            raise RecordingError(f"{name}: samples are not 0 .. {n - 1} in order")
    if n <= skip:
        raise RecordingError(f"{n} samples recorded, {skip} to skip")
    r = excitation.signal(n)
    if excitation.point == "input":
        implied = state["u_raw"] - state["mu"]
        if str(controller["controller_type"]) not in MULTIRATE_LAWS:
            implied = implied - state["nn_output"]
    else:
        implied = meas["y"] - state["y"]
    deviation = float(np.max(np.abs(implied - r)))
    peak = float(np.max(np.abs(r)))
    if not deviation <= RECONSTRUCTION_TOLERANCE * peak:
        raise RecordingError(f"the recorded excitation differs from the one of the parameters by {deviation:.3g} "
                             f"(peak {peak:.3g})")
    inputs = cmd["u_inputs"]
    u = inputs if inputs.ndim == 2 and inputs.shape[1] > 0 else cmd["u"].reshape(-1, 1)
    if not np.all(np.isfinite(u)):
        raise RecordingError("the recorded commands are not all finite (a diverged run)")
    te = float(plant["sample_time"])  # type: ignore[arg-type]
    if not math.isclose(te, excitation.sample_time):
        raise RecordingError(f"plant sample_time {te:g} s differs from the controller's {excitation.sample_time:g} s")
    return LoopRecording(te, excitation.point, excitation, r[skip:], np.asarray(u, float)[skip:],
                         state["e1"][skip:], meas["y"][skip:], deviation, plant, controller)
