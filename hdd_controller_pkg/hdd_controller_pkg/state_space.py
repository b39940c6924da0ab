"""The generic discrete state-space law (controller_type state_space): its file, validated on load.

The law, per sample k (kernels.state_space_update):
    e = (qd - y) / input_unit          (the error, in the file's input unit: tracks on the HDD benchmark)
    u = C x + D e                      (one row per plant input within the sample: 2 for the benchmark's Ts/2 input)
    x <- A x + B e
A file is a numpy ``.npz`` with the arrays ``A`` (n, n), ``B`` (n, 1), ``C`` (p, n), ``D`` (p, 1), the scalars
``dt`` (sample time [s], must equal the loop's) and ``input_unit`` ([m] per unit of e, > 0), and optionally a
``description`` string. ``p`` is the number of commands per sample (half-sample outputs for p = 2).

A switch to this law is bumpless: on its first sample the state moves by the minimum-norm step that makes every
output equal the last command of the law before (x += C^+ (u_last - C x - D e)); the difference then decays with
the law's own dynamics.
"""
from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hdd_common.lti import StateSpace
from hdd_common.param_spec import ParamSpec

STATE_SPACE_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("state_space.file", "", "controller_type state_space: the law's .npz file (A, B, C, D, dt, "
              "input_unit; docs/workbench.md), validated when set"),
)

FILE_KEYS = ("A", "B", "C", "D", "dt", "input_unit")
SAMPLE_TIME_TOLERANCE = 1e-9
"""Relative difference allowed between the file's dt and the loop's sample time (a file written with a rounded
Ts is the same rate)."""


@dataclass(frozen=True)
class StateSpaceLaw:
    """A validated law: the model (error -> commands), its input unit and what the file says of itself."""

    model: StateSpace
    input_unit: float
    description: str
    spectral_radius: float
    path: str = ""

    @property
    def stable(self) -> bool:
        """Whether the controller alone is stable (all eigenvalues of A inside the unit circle)."""
        return self.spectral_radius < 1.0

    @property
    def num_outputs(self) -> int:
        return self.model.num_outputs

    def bumpless_gain(self) -> np.ndarray:
        """C^+ (n, p): the minimum-norm state step per unit of output difference (zeros for a static law)."""
        if self.model.num_states == 0:
            return np.zeros((0, self.model.num_outputs))
        return np.ascontiguousarray(np.linalg.pinv(self.model.C))

    def summary(self) -> str:
        """One line for a log: size, outputs, rate and whether the controller alone is stable."""
        m = self.model
        stable = "stable" if self.stable else "UNSTABLE (open-loop controller)"
        return (f"state_space {self.path or '(in memory)'}: {m.num_states} states, {m.num_outputs} commands per "
                f"sample, dt = {m.dt:.6g} s, input unit {self.input_unit:g} m, spectral radius "
                f"{self.spectral_radius:.6f} ({stable})")


def law_reasons(A: object, B: object, C: object, D: object, dt: object, input_unit: object,
                sample_time: float | None) -> list[str]:
    """Why these arrays are not a usable law (empty: usable)."""
    reasons: list[str] = []
    arrays = {}
    for name, value in (("A", A), ("B", B), ("C", C), ("D", D)):
        try:
            a = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            reasons.append(f"{name}: not a numeric array")
            continue
        if a.ndim != 2:
            reasons.append(f"{name}: must be a 2-D array, got {a.ndim}-D shape {a.shape}")
            continue
        if not np.all(np.isfinite(a)):
            reasons.append(f"{name}: has non-finite entries")
        arrays[name] = a
    if len(arrays) == 4:
        a, b, c, d = arrays["A"], arrays["B"], arrays["C"], arrays["D"]
        n = a.shape[0]
        if a.shape != (n, n):
            reasons.append(f"A: must be square, got {a.shape}")
        if b.shape != (n, 1):
            reasons.append(f"B: must be ({n}, 1) (one error input), got {b.shape}")
        p = c.shape[0]
        if p < 1 or c.shape != (p, n):
            reasons.append(f"C: must be (p >= 1, {n}), got {c.shape}")
        if d.shape != (max(p, 1), 1):
            reasons.append(f"D: must be ({max(p, 1)}, 1), got {d.shape}")
    for name, value, positive in (("dt", dt, True), ("input_unit", input_unit, True)):
        try:
            v = float(np.asarray(value).reshape(()))
        except (TypeError, ValueError):
            reasons.append(f"{name}: must be a scalar number, got {value!r}")
            continue
        if not math.isfinite(v) or (positive and v <= 0.0):
            reasons.append(f"{name}: must be finite and > 0, got {v!r}")
        elif name == "dt" and sample_time is not None and abs(v - sample_time) > SAMPLE_TIME_TOLERANCE * sample_time:
            reasons.append(f"dt: the file's sample time {v!r} s differs from the loop's sample_time "
                           f"{sample_time!r} s")
    return reasons


def make_law(A: object, B: object, C: object, D: object, dt: float | np.ndarray, input_unit: float | np.ndarray, description: str = "",
             sample_time: float | None = None, path: str = "") -> StateSpaceLaw:
    """A validated law from arrays; ValueError with every reason for a bad one."""
    reasons = law_reasons(A, B, C, D, dt, input_unit, sample_time)
    if reasons:
        raise ValueError("; ".join(reasons))
    model = StateSpace(np.asarray(A, float), np.asarray(B, float), np.asarray(C, float), np.asarray(D, float),
                       float(dt))
    radius = float(np.max(np.abs(np.linalg.eigvals(model.A)))) if model.num_states else 0.0
    return StateSpaceLaw(model, float(input_unit), str(description), radius, path)


def load_law(path: str, sample_time: float | None = None) -> StateSpaceLaw:
    """Read and validate a law file (.npz); ValueError naming the file and every reason for a bad one."""
    if not path:
        raise ValueError("state_space.file: controller_type state_space needs a file (got '')")
    if not os.path.isfile(path):
        raise ValueError(f"state_space.file: no such file {path!r}")
    try:
        with np.load(path, allow_pickle=False) as data:
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise ValueError("a single array, not an .npz archive")
            names = set(data.files)
            arrays = {k: np.array(data[k]) for k in FILE_KEYS if k in names}
            description = str(data["description"]) if "description" in names else ""
    except Exception as exc:  # noqa: BLE001 - a corrupt or non-npz file: say so with its reason
        raise ValueError(f"state_space.file {path!r}: not a readable .npz ({type(exc).__name__}: {exc})") from None
    missing = [k for k in FILE_KEYS if k not in arrays]
    if missing:
        raise ValueError(f"state_space.file {path!r}: missing array(s) {', '.join(missing)} (needs "
                         f"{', '.join(FILE_KEYS)})")
    try:
        return make_law(arrays["A"], arrays["B"], arrays["C"], arrays["D"], arrays["dt"], arrays["input_unit"],
                        description, sample_time, path)
    except ValueError as exc:
        raise ValueError(f"state_space.file {path!r}: {exc}") from None


@lru_cache(maxsize=16)
def _cached_law(path: str, mtime_ns: int, size: int, sample_time: float) -> StateSpaceLaw:
    return load_law(path, sample_time)


def law_of(path: str, sample_time: float) -> StateSpaceLaw:
    """load_law, cached while the file is unchanged (a node validates its parameters on every change)."""
    try:
        st = os.stat(path)
    except OSError:
        return load_law(path, sample_time)  # raises with the reason
    return _cached_law(path, st.st_mtime_ns, st.st_size, float(sample_time))


def state_space_reasons(values: Mapping[str, object]) -> list[str]:
    """Consistency check of the controller parameters: with controller_type state_space, state_space.file must
    load and validate at sample_time."""
    if values.get("controller_type") != "state_space":
        return []
    try:
        law_of(str(values.get("state_space.file", "")), float(values["sample_time"]))  # type: ignore[arg-type]
    except ValueError as exc:
        return [str(exc)]
    return []


def save_law(path: str, model: StateSpace, input_unit: float, description: str = "") -> StateSpaceLaw:
    """Write ``model`` (error [input_unit] -> commands) as a law file after validating it; returns the law."""
    law = make_law(model.A, model.B, model.C, model.D, model.dt, input_unit, description, None, path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "wb") as f:
        np.savez(f, A=law.model.A, B=law.model.B, C=law.model.C, D=law.model.D, dt=np.float64(law.model.dt),
                 input_unit=np.float64(input_unit), description=np.str_(description))
    return law


def from_pes_controller(controller: StateSpace) -> StateSpace:
    """A controller from the PES (y - qd) to the commands as this law's error (qd - y) model: B and D negated."""
    return StateSpace(controller.A, -controller.B, controller.C, -controller.D, controller.dt)


def to_pes_controller(model: StateSpace) -> StateSpace:
    """The inverse of from_pes_controller: the law's model seen from the PES."""
    return from_pes_controller(model)
