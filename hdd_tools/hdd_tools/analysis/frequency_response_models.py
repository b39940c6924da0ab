"""Analytic frequency responses of the linearised loops (python-control), the measured ones' references, and how
a measured curve is compared with its analytic one.

* LuGre VCM: the presliding plant and the controllers' linear parts of analysis.margins (plant_of, controller_tf,
  open_loop: one definition each), the plant discretised by ZOH at Te as the nodes sample it. In presliding the
  bristles follow the head (z' = q' - s0 |q'| z / g(q') ~ q' while s0 |z| << fc), so the friction is a spring and a
  damper about the operating point: F = s0 (q - q_op) + (s1 + s2) q'. The operating point here is q_op = 0 at
  rest with z_op = 0, where the dropped term s0 |q'| z / g is of second order in the motion.
* HDD benchmark: the lifted plant of design.models (two half-sample inputs, output at Ts [track]) and the law's
  state space (error [track] -> one command per half-sample [A]). With commands (u_0, u_1) = (C_0 e, C_1 e) the
  loop broken at the error is L = P_0 C_0 + P_1 C_1 (P_j: the plant from half-sample input j); P = P_0 + P_1 is
  the plant seen by a command held over the whole sample (the input excitation adds r to both halves).
Every loop: S = 1 / (1 + L), T = 1 - S = L / (1 + L), from the error e = qd - y to the loop's signals.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import control
import numpy as np

from hdd_common.drive_geometry import TRACK_PITCH
from hdd_common.lti import StateSpace
from hdd_controller_pkg.benchmark_baseline import error_to_command
from hdd_controller_pkg.excitation import Excitation
from hdd_controller_pkg.state_space import load_law
from hdd_plant_pkg.benchmark.parameter_sets import SECTORS_PER_REVOLUTION
from hdd_tools.analysis.frequency_response import Response
from hdd_tools.analysis.margins import controller_tf, open_loop, plant_of
from hdd_tools.design.models import PlantModel, plant_model

COHERENCE_THRESHOLD = 0.9


@dataclass(frozen=True)
class AnalyticLoop:
    frequency: np.ndarray  # [Hz]
    P: np.ndarray  # complex; the plant (held input)
    C: tuple[np.ndarray, ...]  # the law: one response per plant input within the sample
    L: np.ndarray
    S: np.ndarray
    T: np.ndarray


def _on_unit_circle(sys: control.LTI, frequency: np.ndarray, sample_time: float) -> np.ndarray:
    """sys(z) at z = exp(j 2 pi f Te), shaped (outputs, inputs, len(f)) for a state space, (len(f),) for a SISO tf;
    nan at f = 0 (an integrator's pole is at z = 1; the DC bin is never excited)."""
    positive = frequency > 0
    value = np.asarray(sys(np.exp(2j * math.pi * frequency[positive] * sample_time)))
    out = np.full((*value.shape[:-1], len(frequency)), np.nan, dtype=complex)
    out[..., positive] = value
    return out


def _closing(P: np.ndarray, C: tuple[np.ndarray, ...], L: np.ndarray, f: np.ndarray) -> AnalyticLoop:
    with np.errstate(invalid="ignore"):  # nan at f = 0 stays nan
        S = 1.0 / (1.0 + L)
    return AnalyticLoop(f, P, C, L, S, L * S)


def vcm_loop(plant_values: Mapping[str, object], controller_values: Mapping[str, object],
             frequency: np.ndarray) -> AnalyticLoop:
    """The linearised LuGre VCM loop of a (plant, controller) parameter set: P [m/V], C [V/m]."""
    te = float(controller_values["sample_time"])  # type: ignore[arg-type]
    plant = plant_of(plant_values)
    law = controller_tf(controller_values, te)
    P = _on_unit_circle(control.c2d(plant, te, "zoh"), frequency, te)
    C = _on_unit_circle(law, frequency, te)
    return _closing(P, (C,), _on_unit_circle(open_loop(plant, law), frequency, te), frequency)


def law_model(controller_values: Mapping[str, object]) -> StateSpace:
    """The HDD benchmark law's state space, error [track] -> half-sample commands [A]: the baseline's, or a
    state_space.file law's (its error unit rescaled to the track pitch)."""
    kind = str(controller_values["controller_type"])
    te = float(controller_values["sample_time"])  # type: ignore[arg-type]
    if kind == "benchmark_baseline":
        return error_to_command(te)
    if kind == "state_space":
        law = load_law(str(controller_values["state_space.file"]), te)
        m, per_track = law.model, TRACK_PITCH / law.input_unit  # e [input_unit] = e [track] * per_track
        return StateSpace(m.A, m.B * per_track, m.C, m.D * per_track, m.dt)
    raise ValueError(f"no benchmark law model of controller_type {kind!r} here (benchmark_baseline, state_space)")


def _benchmark_model(plant_values: Mapping[str, object]) -> PlantModel:
    return plant_model(int(plant_values["benchmark.parameter_set"]),  # type: ignore[call-overload]
                       int(plant_values["benchmark.variation"]),  # type: ignore[call-overload]
                       float(plant_values["benchmark.input_delay"]))  # type: ignore[arg-type]


def _benchmark_plant(plant_values: Mapping[str, object]) -> StateSpace:
    return _benchmark_model(plant_values).lifted


def benchmark_fast_plant(plant_values: Mapping[str, object]) -> control.StateSpace:
    """The HDD benchmark plant of a parameter set at its input rate Ts/2 (one input [A], position [track]): the
    model the lifted one is built from (frequency_response_lifting: its polyphase components)."""
    f = _benchmark_model(plant_values).fast
    return control.ss(f.A, f.B, f.C, f.D, f.dt)


def settling_samples(plant_values: Mapping[str, object], law: StateSpace, decay: float = 1e-3) -> int:
    """Samples for the HDD benchmark loop's slowest mode (the lifted loop at the PES rate, e = -y) to fall by
    ``decay``: how long the transient from rest lasts before the loop is periodic with its excitation."""
    p = _benchmark_plant(plant_values)
    if float(p.D.max(initial=0.0)) != 0.0 or float(p.D.min(initial=0.0)) != 0.0:
        raise ValueError("the lifted plant has a feed-through: no algebraic loop is closed here")
    A = np.block([[p.A - p.B @ law.D @ p.C, p.B @ law.C], [-law.B @ p.C, law.A]])
    radius = float(np.max(np.abs(np.linalg.eigvals(A))))
    if not radius < 1.0:
        raise ValueError(f"the loop is not stable (spectral radius {radius:.6f})")
    return int(math.ceil(math.log(decay) / math.log(radius)))


def benchmark_loop(plant_values: Mapping[str, object], law: StateSpace, frequency: np.ndarray) -> AnalyticLoop:
    """The HDD benchmark loop of a plant parameter set (its variation and input delay) with ``law``: P [track/A],
    C_j [A/track]."""
    p = _benchmark_plant(plant_values)
    te = float(p.dt)
    Pj = _on_unit_circle(control.ss(p.A, p.B, p.C, p.D, te), frequency, te)[0]  # (inputs, f)
    Cj = _on_unit_circle(control.ss(law.A, law.B, law.C, law.D, te), frequency, te)[:, 0]  # (outputs, f)
    if Pj.shape[0] != Cj.shape[0]:
        raise ValueError(f"the law has {Cj.shape[0]} commands per sample, the plant {Pj.shape[0]} inputs")
    return _closing(Pj.sum(axis=0), tuple(Cj), np.sum(Pj * Cj, axis=0), frequency)


def compared_bins(excitation: Excitation, plant_model: str, size: int) -> np.ndarray:
    """Mask (``size`` bins of one period) of the excited bins a measurement is compared on: on the HDD benchmark
    not those on a spindle harmonic, where the periodic runout is a sinusoid of the excitation's own frequency,
    coherent with it over every period: it biases the estimate while the coherence stays high (with 1024 samples a
    period, bin 256: 6600 Hz = 55 x 120 Hz)."""
    bins = excitation.bins()
    if plant_model == "hdd_benchmark":
        bins = bins[(bins * SECTORS_PER_REVOLUTION) % excitation.period != 0]
    mask = np.zeros(size, dtype=bool)
    mask[bins] = True
    return mask


@dataclass(frozen=True)
class Deviation:
    worst_db: float  # max |20 log10 |measured / analytic|| over the compared bins (nan: none compared)
    worst_deg: float  # max |angle(measured / analytic)|
    coherent_fraction: float  # share of the excited bins with coherence > the threshold
    compared: int  # how many bins that is

    def within(self, db: float = 1.0, deg: float = 5.0) -> bool:
        return self.compared > 0 and self.worst_db <= db and self.worst_deg <= deg


def deviation(measured: Response, analytic: np.ndarray, excited: np.ndarray,
              threshold: float = COHERENCE_THRESHOLD) -> Deviation:
    """Measured against analytic on the excited bins whose coherence is above ``threshold``."""
    good = excited & (measured.coherence > threshold) & np.isfinite(measured.value)
    if not good.any():
        return Deviation(math.nan, math.nan, 0.0, 0)
    ratio = measured.value[good] / analytic[good]
    return Deviation(float(np.max(np.abs(20.0 * np.log10(np.abs(ratio))))),
                     float(np.max(np.abs(np.degrees(np.angle(ratio))))), float(good.sum() / excited.sum()),
                     int(good.sum()))


@dataclass(frozen=True)
class SensitivityFigures:
    peak_db: float  # max |S| [dB]
    peak_hz: float
    minus_3db_hz: float  # first frequency where |S| rises through -3 dB (the error-rejection bandwidth)
    zero_db_hz: float  # first frequency where |S| rises through 0 dB
    crossover_hz: float  # first frequency where |L| falls through 0 dB (the open loop's gain crossover)


def first_crossing(frequency: np.ndarray, level_db: np.ndarray, level: float, rising: bool) -> float:
    """The first frequency where ``level_db`` crosses ``level`` (upwards if ``rising``), interpolated in log f."""
    above = level_db >= level if rising else level_db <= level
    hits = np.flatnonzero(~above[:-1] & above[1:])
    if hits.size == 0:
        return math.nan
    i = int(hits[0])
    a, b = level_db[i], level_db[i + 1]
    w = (level - a) / (b - a)
    return float(10.0 ** (math.log10(frequency[i]) + w * (math.log10(frequency[i + 1]) - math.log10(frequency[i]))))


def sensitivity_figures(frequency: np.ndarray, S: np.ndarray, L: np.ndarray) -> SensitivityFigures:
    """Peak, bandwidths and crossover of one loop's S and L on the frequencies given (the caller picks them:
    every coherent bin of a measurement, or a fine grid of the analytic curves)."""
    s_db = 20.0 * np.log10(np.abs(S))
    peak = int(np.argmax(s_db))
    return SensitivityFigures(float(s_db[peak]), float(frequency[peak]), first_crossing(frequency, s_db, -3.0, True),
                              first_crossing(frequency, s_db, 0.0, True),
                              first_crossing(frequency, 20.0 * np.log10(np.abs(L)), 0.0, False))
