"""Sampled controllers behind one interface: RISE + NN feedforward, and PD.

Each owns its Reference and FilteredDifference; ``update(k, y_k)`` returns everything the
ControllerState / VcmCommand messages carry. Samples must arrive in order (k, k+1, ...);
repeating the last k returns the same output without touching the state.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

from hdd_common.param_spec import merged_or_raise
from hdd_common.saturation import sat
from hdd_controller_pkg import parameters
from hdd_controller_pkg.derivative import FilteredDifference
from hdd_controller_pkg.nn import NnFeedforward, RbfNetwork, grid_centres
from hdd_controller_pkg.pd import PdFeedback
from hdd_controller_pkg.reference import Reference
from hdd_controller_pkg.rise import RiseFeedback

@dataclass(slots=True)
class ControlOutput:
    """Controller state after computing u_k (mirrors ControllerState.msg / VcmCommand.msg)."""

    controller_type: str
    qd: float
    qd_dot: float
    qd_ddot: float
    y: float
    e1: float
    e1_dot: float
    e2: float
    mu: float
    nn_output: float
    weight_norm: float
    weights: tuple[float, ...]
    u_raw: float
    u: float
    saturated: bool


class Controller(Protocol):
    """What the controller node and the in-process simulator drive."""

    sample_time: float

    def update(self, k: int, y: float) -> ControlOutput:
        """Command for measurement y_k of sample k."""
        ...


class _SampledBase:
    """Shared sample bookkeeping, reference and velocity estimate."""

    controller_type = ""

    def __init__(self, sample_time: float, u_max: float, reference: Reference,
                 derivative: FilteredDifference) -> None:
        self.sample_time = sample_time
        self.u_max = u_max
        self.reference = reference
        self.derivative = derivative
        self._last_k: int | None = None
        self._last: ControlOutput | None = None
        self.bumpless_target: float | None = None  # command the next update must reproduce (switch)

    def _errors(self, k: int, y: float) -> tuple[float, float, float, float, float] | None:
        """(qd, qd', qd'', e1, e1') of sample k, advancing the velocity estimate; None when k repeats the last
        sample (its answer is the last output); ValueError for any other order or a non-finite y."""
        last_k = self._last_k
        if last_k is not None and k != last_k + 1:
            self._out_of_order(k)
            return None
        if not math.isfinite(y):
            raise ValueError(f"update({k}): measurement must be finite, got {y!r}")
        self._last_k = k
        qd, qd_dot, qd_ddot = self.reference.at(k * self.sample_time)
        return qd, qd_dot, qd_ddot, qd - y, qd_dot - self.derivative.update(y)

    def _out_of_order(self, k: int) -> ControlOutput:
        """The answer to a sample k that is not the next one: the last output again, or ValueError."""
        if k == self._last_k:
            assert self._last is not None
            return self._last
        raise ValueError(f"update({k}) out of order: expected sample {self._last_k + 1}")  # type: ignore[operator]


class RiseNnController(_SampledBase):
    """u = F_hat + mu (eq. 21): RISE feedback (eq. 16) plus optional NN feedforward."""

    controller_type = "rise_nn"

    def __init__(self, sample_time: float, u_max: float, reference: Reference,
                 derivative: FilteredDifference, alpha1: float, rise: RiseFeedback,
                 nn: NnFeedforward, nn_enabled: bool = True) -> None:
        super().__init__(sample_time, u_max, reference, derivative)
        self.alpha1 = alpha1
        self.rise = rise
        self.nn = nn
        self.nn_enabled = nn_enabled

    def update(self, k: int, y: float) -> ControlOutput:
        """Command for measurement y_k."""
        errors = self._errors(k, y)
        if errors is None:
            return self._last  # type: ignore[return-value]
        qd, qd_dot, qd_ddot, e1, e1_dot = errors
        e2 = e1_dot + self.alpha1 * e1
        nn = self.nn
        if self.bumpless_target is not None:
            # First sample after a switch: the RISE integral absorbs the difference, so u_k = u_(k-1).
            self.rise.reseed(self.bumpless_target - (nn.output if self.nn_enabled else 0.0), e2)
            self.bumpless_target = None
        mu = self.rise.update(e2)
        if self.nn_enabled:
            f_hat = nn.update(qd, qd_dot, qd_ddot, e2)
            weights = tuple(nn.last_weights.tolist())
            norm = nn.last_weight_norm
        else:
            f_hat, w = 0.0, nn.weights
            weights, norm = tuple(w.tolist()), nn.weight_norm(w)
        u_raw = f_hat + mu
        out = self._last = ControlOutput(
            self.controller_type, qd, qd_dot, qd_ddot, y, e1, e1_dot, e2, mu, f_hat, norm, weights, u_raw,
            sat(u_raw, self.u_max), abs(u_raw) > self.u_max)
        return out


class PdController(_SampledBase):
    """u = Kp e1 + Kd e1' (saturated); e2, nn_output are 0 and weights empty."""

    controller_type = "pd"

    def __init__(self, sample_time: float, u_max: float, reference: Reference,
                 derivative: FilteredDifference, pd: PdFeedback, bumpless_time_constant: float = 1e-3) -> None:
        super().__init__(sample_time, u_max, reference, derivative)
        self.pd = pd
        self.offset = 0.0
        self.offset_decay = math.exp(-sample_time / bumpless_time_constant)

    def update(self, k: int, y: float) -> ControlOutput:
        """Command for measurement y_k."""
        errors = self._errors(k, y)
        if errors is None:
            return self._last  # type: ignore[return-value]
        qd, qd_dot, qd_ddot, e1, e1_dot = errors
        mu = self.pd.update(e1, e1_dot)
        if self.bumpless_target is not None:
            # PD has no state to absorb a switch: start from the last command and let the offset decay.
            self.offset = self.bumpless_target - mu
            self.bumpless_target = None
        mu += self.offset
        self.offset *= self.offset_decay
        out = self._last = ControlOutput(
            self.controller_type, qd, qd_dot, qd_ddot, y, e1, e1_dot, 0.0, mu, 0.0, 0.0, (), mu,
            sat(mu, self.u_max), abs(mu) > self.u_max)
        return out


def make_controller(values: Mapping[str, object]) -> RiseNnController | PdController:
    """Build the controller named by ``controller_type`` from a flat parameter dict."""
    p = merged_or_raise(parameters.PARAMETERS, values, parameters.CHECKS)
    f = lambda name: float(p[name])  # noqa: E731 - ints are accepted for float parameters
    te = f("sample_time")
    reference = Reference(str(p["reference.type"]), f("reference.target"),
                          f("reference.step_time"), f("reference.amplitude"),
                          f("reference.frequency"))
    derivative = FilteredDifference(te, f("derivative_cutoff_hz"))
    if p["controller_type"] == "pd":
        return PdController(te, f("u_max"), reference, derivative,
                            PdFeedback(f("pd.kp"), f("pd.kd")), f("bumpless_time_constant"))
    network = RbfNetwork(grid_centres(int(p["nn.neurons"]), f("nn.span")),  # type: ignore[call-overload]
                         f("nn.width"))
    nn = NnFeedforward(network, te, f("nn.K"), f("nn.kappa"), parameters.nn_scales(p))
    rise = RiseFeedback(te, f("rise.ks"), f("rise.alpha2"), f("rise.beta1"))
    return RiseNnController(te, f("u_max"), reference, derivative, f("rise.alpha1"), rise, nn,
                            bool(p["nn.enabled"]))


def retuned(old: RiseNnController | PdController, values: Mapping[str, object]) -> RiseNnController | PdController:
    """The controller for `values`, continuing `old`'s run from its next sample.

    Sample bookkeeping and the velocity estimate continue; RISE's integral, e2_0 and the NN's weights and output
    carry over when the law stays RISE-NN (a changed gain then acts from the next sample on). A change of
    controller_type is bumpless: the new law's first command equals the old law's last one (RISE through its
    integral, PD through an offset decaying with `bumpless_time_constant`).
    """
    new = make_controller(values)
    new._last_k, new._last = old._last_k, old._last  # noqa: SLF001 - same class family, state hand-over
    new.derivative._previous = old.derivative._previous  # noqa: SLF001
    new.derivative._value = old.derivative._value  # noqa: SLF001
    if isinstance(old, RiseNnController) and isinstance(new, RiseNnController):
        new.rise._e2_0, new.rise.integral = old.rise._e2_0, old.rise.integral  # noqa: SLF001
        if new.nn.network.size == old.nn.network.size:
            new.nn.weights, new.nn.last_weights, new.nn.output = old.nn.weights, old.nn.last_weights, old.nn.output
            new.nn.last_weight_norm = old.nn.last_weight_norm
    elif isinstance(old, PdController) and isinstance(new, PdController):
        new.offset = old.offset
    elif old._last is not None:  # noqa: SLF001
        new.bumpless_target = old._last.u  # noqa: SLF001
    return new
