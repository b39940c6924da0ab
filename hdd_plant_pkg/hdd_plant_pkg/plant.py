"""VCM plant M q'' + F(q', z) = sat(u) + w_in(t), measured as y = q + w_out + noise.

Lock-step protocol: ``measure(k)`` returns y_k at t_k = k Te (``last_sample`` has the whole PlantSample); the
controller answers u_k; ``advance(u_k)`` integrates [t_k, t_{k+1}) with u_k held (zero-order hold). The arithmetic is the plant kernels'
(hdd_plant_pkg.kernels), run as a batch of one; this class adds the protocol checks and the noise stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hdd_common.layouts.plant_measurement import M_Y, MEASUREMENT_SIZE, PlantSample
from hdd_plant_pkg import kernels
from hdd_plant_pkg.disturbances import InputDisturbance, MeasurementNoise, OutputPulse
from hdd_plant_pkg.lugre import LuGre

__all__ = ["FrictionRipple", "MeasuredPlant", "PlantSample", "VcmPlant", "pack_parameters"]


@dataclass(frozen=True, slots=True)
class FrictionRipple:
    """Position-dependent friction: the LuGre force times 1 + amplitude sin(2 pi q / wavelength) (0: none)."""

    amplitude: float = 0.0
    wavelength: float = 1e-5


def pack_parameters(*, sample_time: float, substeps: int, mass: float, friction: LuGre, u_max: float,
                    input_disturbance: InputDisturbance, output_disturbance: OutputPulse,
                    friction_ripple: FrictionRipple | None = None) -> np.ndarray:
    """The kernels' parameter vector (layout kernels.P_*) of one plant."""
    pp = np.zeros(kernels.PLANT_PARAMS)
    lg, w, wo = friction, input_disturbance, output_disturbance
    pp[kernels.P_TE], pp[kernels.P_SUBSTEPS] = sample_time, substeps
    pp[kernels.P_S0:kernels.P_INV_VS + 1] = (lg.sigma0, lg.sigma1, lg.sigma2, lg.fc, lg.fs - lg.fc, 1.0 / lg.vs)
    pp[kernels.P_INV_M] = 1.0 / mass
    pp[kernels.P_W_KIND:kernels.P_W_F + 1] = (w.code, w.amplitude, w.start_time, w.frequency)
    pp[kernels.P_WOUT_AMP:kernels.P_WOUT_W + 1] = (wo.amplitude, wo.time, wo.width)
    pp[kernels.P_U_MAX] = u_max
    ripple = friction_ripple if friction_ripple is not None else FrictionRipple()
    pp[kernels.P_RIPPLE_AMP] = ripple.amplitude
    pp[kernels.P_RIPPLE_K] = 2.0 * math.pi / ripple.wavelength
    return pp


class MeasuredPlant:
    """What the plants share of the lock-step protocol's measuring side: one kernel call per sample.

    ``measure(k)`` returns y_k, which is all the loop needs; the subclass's ``_measure_row(k)`` leaves sample k's
    measurement row in ``_row`` ((1, 1, MEASUREMENT_SIZE), layout M_*). ``last_sample`` is that row as a
    PlantSample, built on first use (only what records the true state pays for it). ``_measured``: the row holds
    sample ``_k``; a subclass's advance calls ``_advanced`` to start the next sample."""

    _row: np.ndarray
    _row_view: memoryview  # of _row[0, 0]: y_k as a Python float without numpy's indexing (per sample)
    _k: int
    _measured: bool
    _sample: PlantSample | None

    def _measure_row(self, k: int) -> None:
        raise NotImplementedError

    def measure(self, k: int) -> float:
        """y_k, the measurement of sample k (must be the plant's current sample; a repeated k gives the same y_k,
        drawing no new noise)."""
        if k != self._k:
            raise ValueError(f"measure({k}) out of order: the plant is at sample {self._k}")
        if not self._measured:
            self._measure_row(k)
            self._measured = True
        return self._row_view[M_Y]

    @property
    def last_sample(self) -> PlantSample:
        """Measurement and true state of the sample last measured (ValueError before its measure(k))."""
        sample = self._sample
        if sample is None:
            if not self._measured:
                raise ValueError(f"last_sample: sample {self._k} is not measured yet (call measure({self._k}))")
            sample = self._sample = PlantSample(self._k, *self._row[0, 0].tolist())
        return sample

    def _advanced(self) -> None:
        """The plant moved to its next sample (or took over another run): nothing measured there yet."""
        self._measured, self._sample = False, None


class VcmPlant(MeasuredPlant):
    """Voice-coil-motor head with LuGre friction, integrated by fixed-step RK4."""

    def __init__(
        self,
        *,
        sample_time: float = 5e-5,
        substeps: int = 4,
        mass: float = 1.0,
        friction: LuGre | None = None,
        u_max: float = 3.0,
        input_disturbance: InputDisturbance | None = None,
        output_disturbance: OutputPulse | None = None,
        noise: MeasurementNoise | None = None,
        friction_ripple: FrictionRipple | None = None,
    ) -> None:
        if not sample_time > 0.0 or substeps < 1 or not mass > 0.0:
            raise ValueError("VcmPlant needs sample_time > 0, substeps >= 1 and mass > 0")
        self.sample_time = sample_time
        self.substeps = substeps
        self.mass = mass
        self.friction = friction if friction is not None else LuGre()
        self.u_max = u_max
        self.w_in = input_disturbance if input_disturbance is not None else InputDisturbance()
        self.w_out = output_disturbance if output_disturbance is not None else OutputPulse()
        self.noise = noise if noise is not None else MeasurementNoise(0.0, 0)
        self.friction_ripple = friction_ripple if friction_ripple is not None else FrictionRipple()
        self.parameters = pack_parameters(
            sample_time=sample_time, substeps=substeps, mass=mass, friction=self.friction, u_max=u_max,
            input_disturbance=self.w_in, output_disturbance=self.w_out, friction_ripple=self.friction_ripple)
        # A batch of one: (P, 1) parameters, (S, 1) state, one-sample records.
        self._pp = self.parameters.reshape(-1, 1)
        self._ps = kernels.initial_state(1)
        self._work = np.zeros((kernels.PLANT_WORK, 1))
        self._row = np.zeros((1, 1, MEASUREMENT_SIZE))
        self._row_view = memoryview(self._row[0, 0])
        self._noise = np.zeros((1, 1))
        self._u = np.zeros(1)
        self._k = 0
        self._advanced()

    @property
    def k(self) -> int:
        """Index of the next sample to be measured."""
        return self._k

    @property
    def state(self) -> tuple[float, float, float]:
        """True state (q, q_dot, z) at t_k."""
        s = self._ps[:, 0]
        return float(s[kernels.S_Q]), float(s[kernels.S_V]), float(s[kernels.S_Z])

    @property
    def state_vector(self) -> np.ndarray:
        """The kernels' state vector (layout kernels.S_*), a copy."""
        return self._ps[:, 0].copy()

    def _measure_row(self, k: int) -> None:
        self._noise[0, 0] = self.noise(k)
        kernels.plant_measure_batch(self._pp, self._ps, self._noise, self._row, 0, 0, 1)

    def advance(self, u_command: float) -> None:
        """Hold sat(u_command) over [t_k, t_{k+1}) and integrate to sample k+1."""
        if not math.isfinite(u_command):
            raise ValueError(f"advance: command must be finite, got {u_command!r}")
        self._u[0] = u_command
        kernels.plant_advance_batch(self._pp, self._ps, self._u, self._work, 0, 1)
        self._k += 1
        self._advanced()

    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The (P, 1) parameter and (S, 1) state arrays the kernels step (the engine's loop steps them in place)."""
        return self._pp, self._ps

    def continue_from(self, old: VcmPlant) -> None:
        """Take over ``old``'s run: its state (q, q', z, held command, sample index)."""
        if not isinstance(old, VcmPlant):
            raise ValueError("a run-time change cannot change plant_model")
        self._ps[:] = old._ps  # same class
        self._k = int(self._ps[kernels.S_K, 0])
        self._advanced()
