"""The HDD benchmark's own example controller (example1/followdemo.m, H. Uchida): a discrete PID at Ts followed by
four notch filters running at Tc = Ts/2 (a 2x multirate output), as one discrete state space at Ts.

followdemo.m:  C(z) = [Kp (z^2 - z) + Ki z + Kd (z - 1)^2] / (z^2 - z) / g_adjust       (lines 63-70)
                    = [Kp + Ki / (z - 1) + Kd (1 - 1/z)] / g_adjust,   Kp, Ki, Kd = 2, 0.05, 70, g_adjust = 1665
               NF = NF_4100 * NF_8200 * NF_12300 * NF_5000 at Tc = Ts/2 (lines 31-60, MATLAB's product: the
                    signal goes through NF_5000 first)
In example1/SimTrackFollowing.mdl the PID's output (held over Ts) drives the notch cascade at Tc, whose two
outputs per Ts go to the plant input (at Tu = Ts/2). Its error input is 0 - PES (block "Sum", "|+-").
Here that is one state space at Ts: input the PES [track], outputs (u_0, u_1) [A] for the two halves of the sample.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hdd_common.lti import StateSpace, lift_held_input, lti_step, series

PID_GAINS = (2.0, 0.05, 70.0)
"""coef_PID = [P, I, D] (followdemo.m line 64)."""
GAIN_ADJUST = 1.665e3
"""g_adjust (followdemo.m line 69): the PID is divided by it."""
NOTCH_RATE_FACTOR = 2
"""The notches run at Tc = Ts/2 (followdemo.m line 28)."""

# (a, b, c, d) of each notch at Tc, followdemo.m lines 31-57, named by their centre frequency [Hz].
NOTCH_FILTERS: dict[int, tuple[tuple[tuple[float, float], tuple[float, float]], tuple[float, float],
                               tuple[float, float], float]] = {
    4100: (((1.606, -0.8177), (1.0, 0.0)), (0.935, 0.0), (-0.1059, 0.1206), 0.935),
    5000: (((1.533, -0.8506), (1.0, 0.0)), (0.9308, 0.0), (-0.1097, 0.1333), 0.9308),
    8200: (((0.8627, -0.4936), (1.0, 0.0)), (0.7434, 0.0), (-0.2204, 0.4382), 0.7434),
    12300: (((0.2247, -0.4117), (1.0, 0.0)), (0.6945, 0.0), (0.01887, 0.5033), 0.6945),
}
NOTCH_ORDER = (5000, 12300, 8200, 4100)
"""Signal order through the cascade (sys_NF_4100 * sys_NF_8200 * sys_NF_12300 * sys_NF_5000, line 60)."""


def pid(sample_time: float, gains: tuple[float, float, float] = PID_GAINS, divisor: float = GAIN_ADJUST
        ) -> StateSpace:
    """The PID from error to command: states (sum of past errors, previous error),
    u = (Kp + Kd) e / g + Ki s / g - Kd e_prev / g."""
    kp, ki, kd = gains
    return StateSpace(np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[1.0], [1.0]]),
                      np.array([[ki / divisor, -kd / divisor]]), np.array([[(kp + kd) / divisor]]), sample_time)


def notch(frequency_hz: int, sample_time: float) -> StateSpace:
    """One notch filter of followdemo.m at its rate Tc."""
    a, b, c, d = NOTCH_FILTERS[frequency_hz]
    return StateSpace(np.array(a), np.array(b).reshape(2, 1), np.array(c).reshape(1, 2), np.array([[d]]),
                      sample_time)


def notch_cascade(sample_time: float) -> StateSpace:
    """The four notches in series at Tc = ``sample_time``."""
    cascade = notch(NOTCH_ORDER[0], sample_time)
    for frequency in NOTCH_ORDER[1:]:
        cascade = series(cascade, notch(frequency, sample_time))
    return cascade


def error_to_command(sample_time: float) -> StateSpace:
    """PID then the held-input notch cascade: error e [track] -> (u_0, u_1) [A], at Ts."""
    return series(pid(sample_time), lift_held_input(notch_cascade(sample_time / NOTCH_RATE_FACTOR),
                                                    NOTCH_RATE_FACTOR))


def bumpless_state(sample_time: float, error: float, previous_error: float, command: float) -> np.ndarray:
    """Initial-value compensation for a switch to the baseline (a seek handing over, seek_baseline.py): a state
    of error_to_command(sample_time) whose two commands for ``error`` [track] this sample both equal ``command``
    [A], the last command of the law before. The PID starts as if fresh (integral 0: the seek model has no bias)
    with its previous error ``previous_error`` (its derivative goes on); the notch cascade's state is the smallest
    (2-norm) that makes both outputs the command. So the difference decays with the notches' poles (|z| <= 0.92 per
    Ts/2) instead of being stored in the slow integral (which, tried, overshot a 10-track seek by 1.1 tracks against
    0.008: docs/seek.md)."""
    controller = pid(sample_time)
    notches = lift_held_input(notch_cascade(sample_time / NOTCH_RATE_FACTOR), NOTCH_RATE_FACTOR)
    pid_state = np.array([0.0, previous_error])
    w = float(controller.C[0] @ pid_state + controller.D[0, 0] * error)  # the PID's output this sample
    wanted = np.full(notches.num_outputs, command) - notches.D[:, 0] * w
    notch_state = np.linalg.lstsq(notches.C, wanted, rcond=None)[0]  # minimum norm: C has full row rank
    return np.concatenate([pid_state, notch_state])  # series(): the PID's states first


def baseline_controller(sample_time: float) -> StateSpace:
    """The controller as the loop sees it: PES [track] -> (u_0, u_1) [A], e = -PES folded into B and D."""
    c = error_to_command(sample_time)
    return StateSpace(c.A, -c.B, c.C, -c.D, c.dt)


@dataclass
class BaselineController:
    """Stateful wrapper for one run (a node or a test): ``update(pes)`` returns the commands of the sample."""

    sample_time: float
    model: StateSpace = field(init=False)
    x: np.ndarray = field(init=False)
    _x_next: np.ndarray = field(init=False, repr=False)
    _u: np.ndarray = field(init=False, repr=False)
    _y: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.model = baseline_controller(self.sample_time)
        self.x = np.zeros(self.model.num_states)
        self._x_next = np.zeros(self.model.num_states)
        self._u = np.zeros(1)
        self._y = np.zeros(self.model.num_outputs)

    @property
    def input_rate_factor(self) -> int:
        return self.model.num_outputs

    def update(self, pes: float) -> tuple[float, ...]:
        """Commands (u_0, u_1) [A] for the PES [track] of this sample; the state advances one sample."""
        self._u[0] = pes
        m = self.model
        lti_step(m.A, m.B, m.C, m.D, self.x, self._u, self._x_next, self._y)
        self.x, self._x_next = self._x_next, self.x
        return tuple(float(v) for v in self._y)

    def reset(self) -> None:
        self.x[:] = 0.0
