"""The servo cycle of one seek: seek -> settle (PTOS, seek.py) -> follow (the track follower), and its metrics.

No middleware: the controller node (seek_action.py) and the tests drive it sample by sample. The follower is the
node's own law (controller_type) with a step reference at the target; it takes over bumpless from the seek's
last command (SampledController.continue_from_state; the benchmark baseline: seek_baseline.BaselineFollower, in
process only, whose two commands per sample are ``SeekServo.commands``). Mode names go into
ControlOutput.controller_type, so the recorded controller state shows the mode of every sample.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hdd_controller_pkg import kernels as K
from hdd_controller_pkg import seek as S
from hdd_controller_pkg.controllers import ControlOutput, SampledController, make_controller
from hdd_controller_pkg.derivative import filter_pole
from hdd_controller_pkg.seek_baseline import BASELINE, BaselineFollower

WRITE_BAND, READ_BAND = 0.10, 0.15  # seek-time bands, fractions of the track pitch


def pack_seek_parameters(values: Mapping[str, object], target: float) -> np.ndarray:
    """The seek's parameter vector (layout seek.S_*) for validated controller values and a target [m]."""
    f = lambda name: float(values[name])  # noqa: E731
    u_max, b, alpha, y_l = f("u_max"), f("seek.acceleration_gain"), f("seek.discount_factor"), f(
        "seek.switching_distance")
    sp = np.zeros(S.SEEK_PARAMETER_SIZE)
    sp[S.S_TARGET], sp[S.S_U_MAX], sp[S.S_SWITCH] = target, u_max, y_l
    sp[S.S_K1], sp[S.S_K2] = S.ptos_gains(u_max, b, y_l, alpha)
    sp[S.S_DECEL2] = 2.0 * alpha * b * u_max
    sp[S.S_V_LIMIT], sp[S.S_WINDOW] = f("seek.velocity_limit"), f("seek.settle_window")
    sp[S.S_TE] = f("sample_time")
    sp[S.S_POLE] = filter_pole(f("sample_time"), f("derivative_cutoff_hz"))
    return sp


def follower_values(values: Mapping[str, object], target: float) -> dict[str, object]:
    """The follower's parameters: the node's, with a step reference held at the target."""
    return {**values, "reference.type": "step", "reference.target": target, "reference.step_time": 0.0}


def make_follower(values: Mapping[str, object]) -> SampledController | BaselineFollower:
    """The law named by controller_type: a SampledController, or the benchmark baseline's in-process follower."""
    return BaselineFollower(values) if values["controller_type"] == BASELINE else make_controller(values)


def goal_reason(values: Mapping[str, object], target: float) -> str | None:
    """Why a goal position [m] is refused (None: accepted)."""
    limit = int(values["seek.max_track"]) * float(values["seek.track_pitch"])  # type: ignore[call-overload]
    if not math.isfinite(target):
        return f"target position {target!r} is not finite"
    if abs(target) > limit:
        return f"target {target:g} m is beyond the stroke +-{limit:g} m (seek.max_track {values['seek.max_track']})"
    return None


@dataclass
class SeekReport:
    """What the Seek action's result carries (times in s, overshoot in tracks)."""

    settled: bool
    seek_time: float
    seek_time_read: float
    settle_time: float
    overshoot_tracks: float
    peak_command: float
    rms_command: float
    target_position: float
    start_sample: int
    switch_sample: int


class SeekServo:
    """One seek, from the state of the law that ran until now (its last command and velocity estimate)."""

    def __init__(self, values: Mapping[str, object], target: float, state: np.ndarray,
                 last: ControlOutput | None) -> None:
        self.values = dict(values)
        self.target = target
        self.sp = pack_seek_parameters(values, target)
        self.cs = np.array(state[:K.X_W], dtype=float)  # the slots the seek uses (and hands over)
        self._out = np.zeros(len(K.OUTPUT_FIELDS))
        self._last = last
        self.follower: SampledController | BaselineFollower | None = None
        self.mode = S.MODE_SEEK
        te = float(values["sample_time"])
        self.pitch = float(values["seek.track_pitch"])
        self.sample_time = te
        self.dwell = max(1, round(float(values["seek.settle_dwell"]) / te))
        self.timeout = max(1, round(float(values["seek.timeout"]) / te))
        # Metrics, accumulated per sample.
        self.start: int | None = None
        self.switch: int = -1
        self.samples = 0
        self.peak = 0.0
        self.sum_u2 = 0.0
        self.last_out = {WRITE_BAND: -1, READ_BAND: -1}  # last sample outside each band
        self.start_y = 0.0
        self.overshoot = 0.0
        self.velocity = 0.0

    def update(self, k: int, y: float) -> ControlOutput:
        """The command for y_k."""
        if self.start is None:
            self.start, self.start_y = k, y
        if self.follower is None:
            mode = S.seek_update(self.sp, self.cs, float(k), y, self._out)
            if mode != S.MODE_FOLLOW:
                self.mode = mode
                row = self._out.tolist()
                out = ControlOutput(S.MODES[mode], *row[:K.O_W_NORM + 1], (), row[K.O_U_RAW], row[K.O_U],
                                    row[K.O_SATURATED] != 0.0)
                self.velocity = float(self.cs[K.X_VELOCITY])
                self._record(k, y, out.u)
                self._last = out
                return out
            self.follower = make_follower(follower_values(self.values, self.target))
            self.follower.continue_from_state(self.cs, self._last)
            self.mode, self.switch = S.MODE_FOLLOW, k
        self.follower.update(k, y)
        followed = self.follower.last_output  # the whole output: the seek action reports it every sample
        assert followed is not None
        self.velocity = float(self.follower.state[K.X_VELOCITY])
        self._record(k, y, followed.u)
        return followed

    def retarget(self, target: float) -> None:
        """A new goal preempts this one: seek on to ``target`` from where the head is (metrics restart)."""
        state = self.state
        self.__init__(self.values, target, state, self._last)  # type: ignore[misc]

    @property
    def state(self) -> np.ndarray:
        """The running law's state (the seek's slots, or the follower's whole vector)."""
        return self.follower.state if self.follower is not None else self.cs.copy()

    @property
    def last_output(self) -> ControlOutput | None:
        return self._last if self.follower is None else self.follower.last_output

    @property
    def commands(self) -> tuple[float, ...] | None:
        """The latest sample's commands, one per plant input, when the law gives more than one per sample (the
        benchmark baseline); None: the single command ``last_output.u`` on every input (the seek, the others)."""
        return self.follower.commands if isinstance(self.follower, BaselineFollower) else None

    def _record(self, k: int, y: float, u: float) -> None:
        self.samples += 1
        self.peak = max(self.peak, abs(u))
        self.sum_u2 += u * u
        e = self.target - y
        for band in self.last_out:
            if abs(e) > band * self.pitch:
                self.last_out[band] = k
        direction = math.copysign(1.0, self.target - self.start_y)
        self.overshoot = max(self.overshoot, -direction * e)

    @property
    def track_error(self) -> float:
        """(target - y) / pitch of the latest sample."""
        out = self.last_output
        return 0.0 if out is None else (self.target - out.y) / self.pitch

    @property
    def settled(self) -> bool:
        """After the switch, inside the write band for the settle dwell."""
        k = self.start + self.samples - 1 if self.start is not None else -1
        return self.switch >= 0 and k - max(self.last_out[WRITE_BAND], self.switch - 1) >= self.dwell

    @property
    def timed_out(self) -> bool:
        return self.samples >= self.timeout

    def report(self) -> SeekReport:
        """The metrics so far."""
        te, start = self.sample_time, self.start if self.start is not None else 0
        seek_time = lambda band: (self.last_out[band] + 1 - start) * te  # noqa: E731 - first sample inside
        settle = (self.last_out[WRITE_BAND] + 1 - self.switch) * te if self.switch >= 0 else math.nan
        return SeekReport(self.settled, seek_time(WRITE_BAND), seek_time(READ_BAND), max(settle, 0.0),
                          self.overshoot / self.pitch, self.peak, math.sqrt(self.sum_u2 / max(self.samples, 1)),
                          self.target, start, self.switch)
