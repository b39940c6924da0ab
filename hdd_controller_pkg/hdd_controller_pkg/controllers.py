"""The sampled controllers (RISE + NN feedforward, PD, PID) behind one interface.

``update(k, y_k)`` steps the law once and returns the sample's Command (what VcmCommand.msg carries);
``last_output`` is the whole ControlOutput (what ControllerState.msg carries), built from the kernel's output row on
first use, so only what records the state pays for it. Samples must arrive in order (k, k+1, ...); repeating the
last k returns the same command without touching the state. The arithmetic is the
controller kernel's (hdd_controller_pkg.kernels), run as a batch of one; this module packs parameters into the
kernel's vector, hands state over on a run-time change, and checks the protocol.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from hdd_common.drive_geometry import TRACK_PITCH
from hdd_common.layouts.controller_output import OUTPUT_SIZE, Command, ControlOutput
from hdd_common.param_spec import merged_or_raise
from hdd_controller_pkg import kernels as K
from hdd_controller_pkg import parameters
from hdd_controller_pkg.anti_windup import ANTI_WINDUP_STRATEGIES
from hdd_controller_pkg.benchmark_baseline import error_to_command
from hdd_controller_pkg.derivative import filter_pole
from hdd_controller_pkg.excitation import Excitation
from hdd_controller_pkg.nn import grid_centres
from hdd_controller_pkg.reference import Reference
from hdd_controller_pkg.state_space import StateSpaceLaw, law_of

__all__ = ["BaselineArrays", "Command", "ControlOutput", "SampledController", "StateSpaceArrays", "make_controller",
           "pack_parameters", "retuned"]


def pack_parameters(values: Mapping[str, object]) -> np.ndarray:
    """The kernel's parameter vector (layout kernels.C_*) for a validated, complete flat parameter dict."""
    f = lambda name: float(values[name])  # type: ignore[arg-type]  # noqa: E731 - ints are accepted for floats
    te = f("sample_time")
    reference = Reference(str(values["reference.type"]), f("reference.target"), f("reference.step_time"),
                          f("reference.amplitude"), f("reference.frequency"))
    centres = grid_centres(int(values["nn.neurons"]), f("nn.span"))  # type: ignore[call-overload]
    width = f("nn.width")
    n = centres.shape[0] + 1
    cp = np.zeros(K.parameter_size(n))
    cp[K.C_LAW] = K.LAWS.index(str(values["controller_type"]))
    cp[K.C_TE], cp[K.C_U_MAX] = te, f("u_max")
    cp[K.C_REF_KIND:K.C_REF_MAWW + 1] = reference.kernel_arguments()
    cp[K.C_POLE] = filter_pole(te, f("derivative_cutoff_hz"))
    cp[K.C_KP], cp[K.C_KD] = f("pd.kp"), f("pd.kd")
    cp[K.C_OFFSET_DECAY] = math.exp(-te / f("bumpless_time_constant"))
    cp[K.C_ALPHA1], cp[K.C_RISE_GAIN] = f("rise.alpha1"), f("rise.ks") + 1.0
    cp[K.C_ALPHA2], cp[K.C_BETA1] = f("rise.alpha2"), f("rise.beta1")
    cp[K.C_PID_KP:K.C_PID_KFF + 1] = (f("pid.kp"), f("pid.ki"), f("pid.kd"), f("pid.kff"))
    cp[K.C_AW] = ANTI_WINDUP_STRATEGIES.index(str(values["anti_windup.strategy"]))
    cp[K.C_AW_TT] = f("anti_windup.tracking_time_constant")
    cp[K.C_I_MIN], cp[K.C_I_MAX] = f("anti_windup.integral_min"), f("anti_windup.integral_max")
    cp[K.C_NN_ENABLED] = bool(values["nn.enabled"])
    cp[K.C_NN_K], cp[K.C_NN_KAPPA] = f("nn.K"), f("nn.kappa")
    cp[K.C_SQ:K.C_SA + 1] = parameters.nn_scales(values)
    cp[K.C_INV_TWO_W2] = 1.0 / (2.0 * width * width)
    cp[K.C_NN_SIZE] = n
    cp[K.C_CENTRES:] = centres.ravel()
    return cp


class SampledController:
    """One controller run: the kernel's parameter and state vectors, and the sample bookkeeping."""

    def __init__(self, values: Mapping[str, object]) -> None:
        self.values = dict(values)
        self.controller_type = str(values["controller_type"])
        self.sample_time = float(values["sample_time"])  # type: ignore[arg-type]
        self.u_max = float(values["u_max"])  # type: ignore[arg-type]
        self.parameters = pack_parameters(values)
        self.nn_size = int(self.parameters[K.C_NN_SIZE])
        self._reports_weights = self.controller_type == "rise_nn"
        # Batches of one: (1, n) views are what the batch kernel takes.
        self._cp = self.parameters.reshape(1, -1)
        self._cs = K.initial_state(self.nn_size).reshape(1, -1)
        self._out = np.zeros((1, OUTPUT_SIZE))
        self._out_view = memoryview(self._out[0])  # the row read as Python floats, without a list (per sample)
        self._w = np.zeros((1, self.nn_size))
        self._y = np.zeros(1)
        self._last_k: int | None = None
        self._command: Command | None = None  # the latest sample's
        # The latest sample's output: built from _out and _w by last_output on first use (None: not yet).
        self._last: ControlOutput | None = None
        excitation = Excitation.from_values(values)
        # The excitation's samples, precomputed for its window (a pure function of k): added to the error or to
        # the command in _run_law (the engine refuses an active excitation: it steps the kernels alone).
        self.excitation: Excitation | None = excitation if excitation.active else None
        self._excitation_first = 0
        self._excitation_samples = np.zeros(0)
        if self.excitation is not None:
            te = self.sample_time
            self._excitation_first = int(math.floor(excitation.start_time / te))
            last = int(math.ceil((excitation.start_time + excitation.duration) / te)) + 1
            self._excitation_samples = excitation.signal(last)
        self._baseline: BaselineArrays | None = None  # the state-space laws' matrices and state
        if self.controller_type == "benchmark_baseline":
            self._baseline = BaselineArrays(self.sample_time)
        elif self.controller_type == "state_space":
            self._baseline = StateSpaceArrays(law_of(str(values["state_space.file"]), self.sample_time))

    @property
    def state_space_law(self) -> StateSpaceLaw | None:
        """controller_type state_space: the law of state_space.file (None for any other law)."""
        b = self._baseline
        return b.law if isinstance(b, StateSpaceArrays) else None

    @property
    def state(self) -> np.ndarray:
        """The kernel's state vector (layout kernels.X_*), a copy."""
        return self._cs[0].copy()

    @property
    def last_output(self) -> ControlOutput | None:
        """The latest sample's whole output (None before the first sample)."""
        last = self._last
        if last is None and self._command is not None:
            weights = tuple(self._w[0].tolist()) if self._reports_weights else ()
            last = self._last = ControlOutput.of_row(self.controller_type, self._out[0].tolist(), weights)
        return last

    def update(self, k: int, y: float) -> Command:
        """Step the law for measurement y_k of sample k: its command (last_output has the whole output)."""
        if self._run_law(k, y):
            self._last = None
            command = self._command = Command.of_row(self._out_view)
            return command
        return self._command  # type: ignore[return-value]

    def _run_law(self, k: int, y: float) -> bool:
        """Check the sample's order and y_k, then step the law. True: sample k's output row is in _out (weights in
        _w); False: a repeated k, or a state-space law, whose output and command are in _last and _command
        already."""
        last_k = self._last_k
        if last_k is not None and k != last_k + 1:
            if k == last_k:
                return False
            raise ValueError(f"update({k}) out of order: expected sample {last_k + 1}")
        if not math.isfinite(y):
            raise ValueError(f"update({k}): measurement must be finite, got {y!r}")
        r = 0.0
        if self.excitation is not None:
            r = self.excitation_at(k)
            if self.excitation.point == "error":
                y = y - r  # the law's error qd - y gets + r
        if self._baseline is not None:
            self._baseline_update(k, y)
            if r != 0.0 and self.excitation is not None and self.excitation.point == "input":
                self._add_to_command(r)
            return False
        self._y[0] = y
        K.control_update_batch(self._cp, self._cs, float(k), self._y, self._out, self._w)
        self._last_k = k
        if r != 0.0 and self.excitation is not None and self.excitation.point == "input":
            self._out[0, K.O_U] += r
            self._out[0, K.O_U_RAW] += r
        return True

    def excitation_at(self, k: int) -> float:
        """The excitation's value at sample k (0 outside its window or without one)."""
        i = k
        if self.excitation is None or not 0 <= i < len(self._excitation_samples):
            return 0.0
        return float(self._excitation_samples[i])

    def _add_to_command(self, r: float) -> None:
        """An input excitation on a state-space law: every half-sample command gets r (the law's state does not)."""
        last = self._last
        assert last is not None and self._baseline is not None
        inputs = tuple(v + r for v in last.u_inputs)
        self._last = dataclasses.replace(last, u=last.u + r, u_raw=last.u_raw + r, u_inputs=inputs)
        self._command = Command(last.u + r, last.u_raw + r, last.saturated, inputs)

    def _baseline_update(self, k: int, y: float) -> None:
        b = self._baseline
        assert b is not None
        if isinstance(b, StateSpaceArrays):
            K.state_space_update(self._cp[0], self._cs[0], float(k), y, self._out[0], *b.matrices, b.bumpless_gain,
                                 b.x, b.x_next, b.error, b.u, b.position_unit)
        else:
            K.baseline_update(self._cp[0], self._cs[0], float(k), y, self._out[0], *b.matrices, b.x, b.x_next,
                              b.error, b.u, b.position_unit)
        self._last_k = k
        row, inputs = self._out[0].tolist(), tuple(b.u.tolist())
        self._last = ControlOutput.of_row(self.controller_type, row, (), inputs)
        self._command = Command.of_row(row, inputs)

    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The (1, C) parameter and (1, X) state arrays the kernels step (the engine's loop steps them in place)."""
        return self._cp, self._cs

    def continue_from(self, old: SampledController) -> None:
        """Take over ``old``'s run from its next sample (see :func:`retuned`)."""
        K.continue_state(self._cs[0], old._cs[0], old.controller_type == self.controller_type,
                         old.nn_size == self.nn_size)
        last_k = int(self._cs[0, K.X_LAST_K])
        self._last_k = None if last_k < 0 else last_k
        self._last, self._command = old.last_output, old._command
        if self._baseline is not None and old._baseline is not None:
            if self._baseline.same_law(old._baseline):
                self._baseline.x[:] = old._baseline.x
            elif self._cs[0, K.X_LAST_K] >= 0.0:
                # Another state-space law (another file): start fresh, bumpless from the last command.
                self._cs[0, K.X_BUMPLESS] = 1.0
                self._cs[0, K.X_BUMPLESS_TARGET] = old._cs[0, K.X_LAST_U]


    def continue_from_state(self, state: np.ndarray, last: ControlOutput | None) -> None:
        """Take over, from its next sample, the run of another law whose state ``state`` has the kernel's layout
        (e.g. the seek's, seek.py): a bumpless switch, as a change of controller_type is in :func:`retuned`."""
        K.continue_state(self._cs[0], state, False, False)
        last_k = int(self._cs[0, K.X_LAST_K])
        self._last_k = None if last_k < 0 else last_k
        self._last = last
        self._command = None if last is None else Command(last.u, last.u_raw, last.saturated, last.u_inputs)


class BaselineArrays:
    """What kernels.baseline_update steps besides the controller's vectors: the benchmark baseline's matrices
    (benchmark_baseline.error_to_command at the sample time, as the engine's benchmark_runs.baseline_model), its
    state and scratch, and the benchmark's track pitch (the error is in tracks)."""

    def __init__(self, sample_time: float) -> None:
        model = error_to_command(sample_time)
        self.matrices = (model.A, model.B, model.C, model.D)
        self.x = np.zeros(model.num_states)
        self.x_next = np.zeros(model.num_states)
        self.error = np.zeros(1)
        self.u = np.zeros(model.num_outputs)
        self.position_unit = TRACK_PITCH


    def same_law(self, other: BaselineArrays) -> bool:
        """Whether ``other`` steps the same matrices (its state carries over on a retune)."""
        return type(other) is type(self) and all(a.shape == b.shape and np.array_equal(a, b)
                                                  for a, b in zip(self.matrices, other.matrices))


class StateSpaceArrays(BaselineArrays):
    """What kernels.state_space_update steps: a state_space.file law's matrices, its bumpless gain C^+, its state
    and scratch, and its input unit."""

    def __init__(self, law: StateSpaceLaw) -> None:
        m = law.model
        self.law = law
        self.matrices = (m.A, m.B, m.C, m.D)
        self.bumpless_gain = law.bumpless_gain()
        self.x = np.zeros(m.num_states)
        self.x_next = np.zeros(m.num_states)
        self.error = np.zeros(1)
        self.u = np.zeros(m.num_outputs)
        self.position_unit = law.input_unit


def make_controller(values: Mapping[str, object]) -> SampledController:
    """Build the controller named by ``controller_type`` from a flat parameter dict (missing names: defaults)."""
    return SampledController(merged_or_raise(parameters.PARAMETERS, values, parameters.CHECKS))


def retuned(old: SampledController, values: Mapping[str, object]) -> SampledController:
    """The controller for `values`, continuing `old`'s run from its next sample.

    Sample bookkeeping and the velocity estimate continue. With the same law, its state carries over (RISE's
    e2_0 and integral, the PID's integral, the PD offset; the NN's weights and output when the network keeps its
    size), so a changed gain acts from the next sample on. A change of controller_type is bumpless: the new law
    starts fresh and its first command equals the old law's last one (RISE and PID through their integral, PD
    through an offset decaying with `bumpless_time_constant`).
    """
    new = make_controller(values)
    new.continue_from(old)
    return new
