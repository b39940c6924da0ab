"""VCM plant M q'' + F(q', z) = sat(u) + w_in(t), measured as y = q + w_out + noise.

Lock-step protocol: ``measure(k)`` returns y_k at t_k = k Te; the controller answers u_k;
``advance(u_k)`` integrates [t_k, t_{k+1}) with u_k held (zero-order hold).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from hdd_common.jit import jit
from hdd_common.param_spec import merged_or_raise
from hdd_common.saturation import sat
from hdd_plant_pkg import parameters
from hdd_plant_pkg.disturbances import InputDisturbance, MeasurementNoise, OutputPulse, input_disturbance_at
from hdd_plant_pkg.integrator import State
from hdd_plant_pkg.lugre import LuGre, lugre_rates


@jit
def vcm_integrate(q: float, v: float, z: float, u: float, t0: float, dt: float, substeps: int,
                  p: tuple[float, float, float, float, float, float, float, float, float, float],
                  w_kind: int) -> tuple[float, float, float]:
    """(q, q', z) at t0 + dt from (q, q', z) at t0 with u held: ``substeps`` classical RK4 steps of
    q' = v,  v' = (u + w_in(t) - F(v, z)) / M,  z' = LuGre z'(v, z).

    p = (s0, s1, s2, fc, fs - fc, 1/vs, 1/M, w_in amplitude, start time, frequency); w_kind = InputDisturbance.code.
    The same arithmetic, in the same order, as integrator.rk4_integrate on that right-hand side (tested), unrolled
    because it is the plant's hot path (16 right-hand sides per sample)."""
    s0, s1, s2, fc, fs_fc, inv_vs, inv_mass, w_amp, w_t0, w_f = p
    h = dt / substeps
    half = 0.5 * h
    sixth = h / 6.0
    for j in range(substeps):
        t = t0 + j * h
        zd1, f1 = lugre_rates(v, z, s0, s1, s2, fc, fs_fc, inv_vs)
        a1 = (u + input_disturbance_at(w_kind, w_amp, w_t0, w_f, t) - f1) * inv_mass
        q2, v2, z2 = q + half * v, v + half * a1, z + half * zd1
        zd2, f2 = lugre_rates(v2, z2, s0, s1, s2, fc, fs_fc, inv_vs)
        a2 = (u + input_disturbance_at(w_kind, w_amp, w_t0, w_f, t + half) - f2) * inv_mass
        q3, v3, z3 = q + half * v2, v + half * a2, z + half * zd2
        zd3, f3 = lugre_rates(v3, z3, s0, s1, s2, fc, fs_fc, inv_vs)
        a3 = (u + input_disturbance_at(w_kind, w_amp, w_t0, w_f, t + half) - f3) * inv_mass
        q4, v4, z4 = q + h * v3, v + h * a3, z + h * zd3
        zd4, f4 = lugre_rates(v4, z4, s0, s1, s2, fc, fs_fc, inv_vs)
        a4 = (u + input_disturbance_at(w_kind, w_amp, w_t0, w_f, t + h) - f4) * inv_mass
        q = q + sixth * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        z = z + sixth * (zd1 + 2.0 * zd2 + 2.0 * zd3 + zd4)
    return q, v, z


@dataclass(slots=True)
class PlantSample:
    """True state and measurement at t_k (mirrors PlantState.msg + the measured y)."""

    sample: int
    t: float
    y: float
    q: float
    q_dot: float
    z: float
    friction: float
    w_in: float
    w_out: float
    noise: float
    u_applied: float


class VcmPlant:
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
        lg, w = self.friction, self.w_in
        # Constants of the hot path, packed once (friction, mass and w_in are fixed per plant).
        self._kernel_params = (float(lg.sigma0), float(lg.sigma1), float(lg.sigma2), float(lg.fc),
                               float(lg.fs - lg.fc), 1.0 / lg.vs, 1.0 / mass, float(w.amplitude),
                               float(w.start_time), float(w.frequency))
        self._w_kind = w.code
        self._lugre_params = self._kernel_params[:6]
        self._w_params = (self._w_kind, *self._kernel_params[7:])
        self._k = 0
        self._x: State = (0.0, 0.0, 0.0)  # (q, q_dot, z): all initial conditions at the origin
        self._u_held = 0.0
        self._cached: PlantSample | None = None

    @property
    def k(self) -> int:
        """Index of the next sample to be measured."""
        return self._k

    @property
    def state(self) -> State:
        """True state (q, q_dot, z) at t_k."""
        return self._x

    def measure(self, k: int) -> PlantSample:
        """Measurement and true state of sample k (must be the plant's current sample)."""
        if k != self._k:
            raise ValueError(f"measure({k}) out of order: the plant is at sample {self._k}")
        if self._cached is None:
            t = k * self.sample_time
            q, v, z = self._x
            w_out = self.w_out(t)
            noise = self.noise(k)
            # Positional (sample, t, y, q, q_dot, z, friction, w_in, w_out, noise, u_applied): the per-sample path.
            self._cached = PlantSample(
                k, t, q + w_out + noise, q, v, z, lugre_rates(v, z, *self._lugre_params)[1],
                input_disturbance_at(*self._w_params, t), w_out, noise, self._u_held)
        return self._cached

    def advance(self, u_command: float) -> None:
        """Hold sat(u_command) over [t_k, t_{k+1}) and integrate to sample k+1."""
        if not math.isfinite(u_command):
            raise ValueError(f"advance: command must be finite, got {u_command!r}")
        self._u_held = sat(float(u_command), self.u_max)
        q, v, z = self._x
        self._x = vcm_integrate(q, v, z, self._u_held, self._k * self.sample_time, self.sample_time,
                                self.substeps, self._kernel_params, self._w_kind)
        self._k += 1
        self._cached = None


def make_plant(values: Mapping[str, object]) -> VcmPlant:
    """Build a plant from a flat parameter dict (missing names take their defaults)."""
    p = merged_or_raise(parameters.PARAMETERS, values, parameters.CHECKS)
    f = lambda name: float(p[name])  # noqa: E731 - ints are accepted for float parameters
    return VcmPlant(
        sample_time=f("sample_time"),
        substeps=int(p["substeps"]),  # type: ignore[call-overload]
        mass=f("inertia") * (1.0 + f("inertia_error")),
        friction=LuGre(f("lugre.sigma0"), f("lugre.sigma1"), f("lugre.sigma2"),
                       f("lugre.fs"), f("lugre.fc"), f("lugre.vs")),
        u_max=f("u_max"),
        input_disturbance=InputDisturbance(str(p["input_disturbance.kind"]),
                                           f("input_disturbance.amplitude"),
                                           f("input_disturbance.start_time"),
                                           f("input_disturbance.frequency")),
        output_disturbance=OutputPulse(f("output_disturbance.amplitude"),
                                       f("output_disturbance.time"),
                                       f("output_disturbance.width")),
        noise=MeasurementNoise(f("noise.std"), int(p["noise.seed"])),  # type: ignore[call-overload]
    )


def retuned(old: VcmPlant, values: Mapping[str, object]) -> VcmPlant:
    """The plant for `values`, continuing `old`'s state (q, q', z, held command, sample index).

    Called between `advance(u_k)` and `measure(k+1)`, so a change acts from the next sample on.
    """
    new = make_plant(values)
    new._k, new._x, new._u_held = old._k, old._x, old._u_held  # noqa: SLF001 - state hand-over
    return new
