"""The learning study's tasks, frictions and controllers as parameter overrides (no rclpy).

Tasks are periodic sines (the controller's references are steps and sines), each an integer number of 50 us
samples per period:

* ``paper_sine``: the paper's 2 um, 100 Hz sine (u_max 3 V). Peak |qd'| = 1.26 vs, but the 4 um stroke is smaller
  than the LuGre presliding range (fs/s0 = 15 um): the head never slides, friction acts as a spring and damper.
* ``stribeck_2vs``, ``fast_track`` (``stribeck_5vs``), ``stribeck_10vs``: 20 um sines (a 40 um stroke, beyond the
  presliding range) at 16, 40 and 80 Hz, peak |qd'| = 2, 5 and 10 vs (vs = 1 mm/s). Twice per period the head stops
  and slides back through the Stribeck dip; the faster the sine, the shorter the time spent in it. u_max 20 V as in
  ``fast_track`` (hdd_tools/config/fast_track.yaml).

Every run uses the tuned RISE-NN gains (hdd_tools/config/tuned_rise_nn.yaml) or the tuned PD gains
(tuned_pd.yaml): the gains the project reports, tuned on the paper's scenarios, not on these tasks.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from hdd_common.params_file import load_params_file, params_for_node
from hdd_tools.engine.packing import RunValues
from hdd_tools.engine.run_config import config_dir

SAMPLE_TIME = 5e-5
VS = 1e-3  # the paper's Stribeck velocity [m/s]


@dataclass(frozen=True, slots=True)
class Task:
    """A periodic sine: amplitude [m], frequency [Hz], actuator limit [V]."""

    name: str
    amplitude: float
    frequency: float
    u_max: float
    description: str

    @property
    def period_samples(self) -> int:
        n = round(1.0 / (self.frequency * SAMPLE_TIME))
        if not math.isclose(n * self.frequency * SAMPLE_TIME, 1.0, rel_tol=1e-12):
            raise ValueError(f"task {self.name}: the period is not a whole number of samples")
        return n

    @property
    def peak_speed(self) -> float:
        return 2.0 * math.pi * self.frequency * self.amplitude


TASKS: dict[str, Task] = {t.name: t for t in (
    Task("paper_sine", 2e-6, 100.0, 3.0, "the paper's sine, 2 um at 100 Hz (presliding only)"),
    Task("stribeck_2vs", 2e-5, 16.0, 20.0, "20 um at 16 Hz, peak speed 2 vs"),
    Task("fast_track", 2e-5, 40.0, 20.0, "20 um at 40 Hz, peak speed 5 vs (the fast_track scenario)"),
    Task("stribeck_10vs", 2e-5, 80.0, 20.0, "20 um at 80 Hz, peak speed 10 vs"),
)}

# Frictions: plant overrides on the paper's LuGre values (fc 1 N, fs 1.5 N, vs 1 mm/s).
RIPPLE = {"friction_ripple.amplitude": 0.3, "friction_ripple.wavelength": 1e-5}
FRICTIONS: dict[str, dict[str, object]] = {
    "paper": {},
    "coulomb_stiction_x2": {"lugre.fc": 2.0, "lugre.fs": 3.0},
    "stribeck_vs_div10": {"lugre.vs": 1e-4},
    "ripple": dict(RIPPLE),
    "all_changed": {"lugre.fc": 2.0, "lugre.fs": 3.0, "lugre.vs": 1e-4, **RIPPLE},
}
FRICTION_TEXT = {
    "paper": "the paper's LuGre (fc 1 N, fs 1.5 N, vs 1 mm/s)",
    "coulomb_stiction_x2": "Coulomb and stiction doubled (fc 2 N, fs 3 N)",
    "stribeck_vs_div10": "Stribeck velocity / 10 (vs 0.1 mm/s)",
    "ripple": "position ripple: F x (1 + 0.3 sin(2 pi q / 10 um))",
    "all_changed": "all three changes together",
}


def _tuned(name: str) -> dict[str, object]:
    path = Path(config_dir()) / name
    if not path.is_file():
        path = Path(__file__).resolve().parents[2] / "config" / name
    return dict(params_for_node(load_params_file(path), "hdd_controller"))


def tuned_rise_nn() -> dict[str, object]:
    """The tuned RISE-NN gains (flat controller overrides)."""
    return _tuned("tuned_rise_nn.yaml")


def tuned_pd() -> dict[str, object]:
    """The tuned PD gains (flat controller overrides)."""
    return _tuned("tuned_pd.yaml")


def run_values(task: Task, controller: dict[str, object], friction: dict[str, object], seed: int,
               periods: int) -> RunValues:
    """(plant values, controller values) of one run: the task's sine, the friction, the controller overrides."""
    plant: dict[str, object] = {"sample_time": SAMPLE_TIME, "u_max": task.u_max, "noise.seed": seed,
                                "num_samples": periods * task.period_samples, **friction}
    ctrl: dict[str, object] = {"sample_time": SAMPLE_TIME, "u_max": task.u_max, "reference.type": "sine",
                               "reference.amplitude": task.amplitude, "reference.frequency": task.frequency,
                               **controller}
    return plant, ctrl
