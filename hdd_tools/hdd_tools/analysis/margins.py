"""Stability margins of the linearised presliding loop, computed with python-control (no rclpy here).

The loop (docs/margins.md):

* Plant: the VCM, M q'' = u - F, with LuGre in presliding as a spring + damper about the operating point
  (bristles follow the head, z' = q', so F = s0 (q - q_op) + (s1 + s2) q'):  P(s) = 1 / (M s^2 + (s1 + s2) s + s0),
  M = inertia (1 + inertia_error). Valid while |q - q_op| << fs/s0 (15 um with the defaults); a sliding head
  (|q'| >> vs) is outside it.
* Sampling, exactly as the nodes do it: y_k is measured at t_k, u_k is computed from y_k and held by a ZOH over
  [t_k, t_k+1) (no computation delay), so the discrete plant is P(s) discretised by ZOH at Te.
* Controller, as its discrete transfer function from e1 = r - y to u (derivative.py, pd.py, rise.py):
  velocity estimate D(z) = (1 - a)(1 - 1/z) / (Te (1 - a/z)), a = exp(-2 pi fc Te) (a = 0 unfiltered);
  PD: C = kp + kd D;  RISE, its linear part: C = (ks + 1)(D + a1)(1 + a2 Te / (z - 1)) (the left-rectangle
  integral I_{k+1} = I_k + Te (ks + 1) a2 e2_k); PID (when the controller has it): C = kp + kd D + ki Te / (z - 1)
  (its Kff qd'' is feed-forward, outside the loop). Left out: RISE's beta1 sign(e2) term (not linear: a relay whose
  describing-function gain grows without bound as e2 -> 0), the NN feedforward (an adaptive, time-varying
  second integrator of e2), the e2_0 offset (a constant, no effect on stability) and the saturation.
* Continuous reference (Te -> 0): D(s) = s wc / (s + wc) (s unfiltered), the integral a2 / s.

Margins are those of the open loop L = C P broken at the plant input (python-control's stability_margins):
gain margin (x, and dB; also the lower one of a conditionally stable loop), phase margin, the gain-crossover
frequency, the delay margin = PM / w_c (an extra
pure delay the loop tolerates, in seconds and in samples) and the closed-loop poles (z-plane for a sampled loop:
stable iff all |z| < 1; s-plane for the continuous one: stable iff all Re s < 0).

Usage: ``python -m hdd_tools.analysis.margins --scenario step --controller rise_nn`` (one loop at Te, Te/10 and
continuous), ``python -m hdd_tools.analysis.margins`` (every scenario and controller), ``--json``.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import control
import numpy as np

from hdd_common.number_format import format_number
from hdd_controller_pkg.parameters import CONTROLLER_TYPES
from hdd_tools.engine.run_config import ConfigError
from hdd_tools.engine.study_scenarios import STUDY_SCENARIOS, study_config

# The controller types with a linear model here (pid once the controller package has it).
LINEAR_CONTROLLERS = tuple(c for c in ("pd", "rise_nn", "pid") if c in CONTROLLER_TYPES)
NOT_LINEARISED = ("RISE's beta1 sign(e2) term, the NN feedforward, the e2_0 offset and the saturation are left "
                  "out: the margins are those of RISE's linear part")


class MarginsError(ValueError):
    """The loop cannot be linearised (e.g. a controller type with no linear model here)."""


@dataclass(frozen=True)
class LoopMargins:
    """Margins and closed-loop poles of one linearised loop; sample_time None = continuous."""

    sample_time: float | None
    gain_margin: float  # factor by which the gain may grow (inf: no -180 deg crossing above 1)
    gain_margin_db: float
    lower_gain_margin: float  # factor by which it may shrink (0: none, the loop stays stable down to 0)
    phase_margin_deg: float
    crossover_hz: float  # gain crossover (nan: |L| never crosses 1)
    delay_margin_s: float
    delay_margin_samples: float  # delay margin / Te (nan for the continuous loop)
    stable: bool
    pole_radius: float  # max |z| (sampled) or max Re(s) [1/s] (continuous)
    time_constant_s: float  # of the slowest closed-loop pole: -Te / ln max|z|, or -1 / max Re(s) (inf if unstable)
    poles: tuple[complex, ...]

    def as_json(self) -> dict[str, object]:
        """JSON-friendly dict (poles as [re, im], non-finite numbers as None)."""
        d = asdict(self)
        d["poles"] = [[p.real, p.imag] for p in self.poles]
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def presliding_plant(mass: float, sigma0: float, sigma1: float, sigma2: float) -> control.TransferFunction:
    """P(s) = Y(s)/U(s) = 1 / (M s^2 + (s1 + s2) s + s0): the VCM with LuGre as spring + damper (presliding)."""
    if not (mass > 0 and sigma0 >= 0 and sigma1 >= 0 and sigma2 >= 0):
        raise MarginsError("presliding_plant needs mass > 0 and sigma0, sigma1, sigma2 >= 0")
    return control.tf([1.0], [mass, sigma1 + sigma2, sigma0])


def plant_of(plant_values: Mapping[str, object]) -> control.TransferFunction:
    """The presliding plant of a full plant parameter dict (hdd_plant_pkg.parameters names)."""
    f = lambda name: float(plant_values[name])  # type: ignore[arg-type]  # noqa: E731
    return presliding_plant(f("inertia") * (1.0 + f("inertia_error")), f("lugre.sigma0"), f("lugre.sigma1"),
                            f("lugre.sigma2"))


def velocity_estimate(sample_time: float | None, cutoff_hz: float) -> control.TransferFunction:
    """D: y -> velocity estimate (derivative.FilteredDifference); continuous s wc/(s + wc) when sample_time is None."""
    filtered = cutoff_hz > 0 and math.isfinite(cutoff_hz)
    if sample_time is None:
        wc = 2 * math.pi * cutoff_hz
        return control.tf([wc, 0.0], [1.0, wc]) if filtered else control.tf([1.0, 0.0], [1.0])
    a = math.exp(-2 * math.pi * cutoff_hz * sample_time) if filtered else 0.0
    # v_k = a v_{k-1} + (1 - a)(y_k - y_{k-1})/Te  ->  (1 - a)(z - 1) / (Te (z - a))
    return control.tf([(1 - a) / sample_time, -(1 - a) / sample_time], [1.0, -a], sample_time)


def controller_tf(controller_values: Mapping[str, object], sample_time: float | None) -> control.TransferFunction:
    """C: e1 -> u, the controller's linear part sampled at ``sample_time`` (None: continuous)."""
    kind = str(controller_values["controller_type"])
    f = lambda name: float(controller_values[name])  # type: ignore[arg-type]  # noqa: E731
    d = velocity_estimate(sample_time, f("derivative_cutoff_hz"))
    if kind == "pd":
        return f("pd.kp") + f("pd.kd") * d
    if kind == "rise_nn":
        gain, a2 = f("rise.ks") + 1.0, f("rise.alpha2")
        if sample_time is None:
            integral = control.tf([a2], [1.0, 0.0])
        else:
            integral = control.tf([a2 * sample_time], [1.0, -1.0], sample_time)
        return gain * (d + f("rise.alpha1")) * (1 + integral)
    if kind == "pid" and kind in LINEAR_CONTROLLERS:
        if sample_time is None:
            integral = control.tf([f("pid.ki")], [1.0, 0.0])
        else:
            integral = control.tf([f("pid.ki") * sample_time], [1.0, -1.0], sample_time)
        return f("pid.kp") + f("pid.kd") * d + integral
    raise MarginsError(f"no linear model of controller_type {kind!r} (have {', '.join(LINEAR_CONTROLLERS)})")


def open_loop(plant: control.TransferFunction, controller: control.TransferFunction) -> control.TransferFunction:
    """L = C P, the plant discretised by ZOH at the controller's sample time when C is sampled."""
    if controller.dt not in (0, None):
        plant = control.c2d(plant, controller.dt, "zoh")
    return controller * plant


def _poles(loop: control.TransferFunction) -> np.ndarray:
    # Closed-loop characteristic polynomial den(L) + num(L), built directly (no pole-zero cancellation).
    num, den = loop.num[0][0], loop.den[0][0]
    size = max(num.size, den.size)
    char = np.pad(den, (size - den.size, 0)) + np.pad(num, (size - num.size, 0))
    return np.roots(np.trim_zeros(char, "f"))


def loop_margins(loop: control.TransferFunction) -> LoopMargins:
    """Gain, phase and delay margins and closed-loop poles of the open loop ``loop`` (unity negative feedback).

    Every crossing counts (python-control's ``returnall``): the gain margin is the smallest factor > 1 by which
    the gain may grow (the upper margin), the lower gain margin the largest factor < 1 by which it may shrink (a
    conditionally stable loop, e.g. RISE's integral on the lightly damped presliding resonance, has one); the
    phase margin is the smallest over the gain crossovers, the delay margin min over crossovers of PM_i / w_i."""
    sampled = loop.dt not in (0, None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the fall-back from the 'poly' to the 'frd' method is expected here
        gms, pms, _sm, _wpc, wgcs, _wms = control.stability_margins(loop, returnall=True)
    # A "margin" below 1e-6 is the numerical trace of an undamped resonance (|L| infinite there), not a margin.
    gms = [float(g) for g in np.atleast_1d(gms) if math.isfinite(g) and g > 1e-6]
    if sampled:
        # The Nyquist frequency (z = -1) is the edge of python-control's search, and a loop whose phase is -180 deg
        # exactly there (any real L(-1) < 0) is missed by it: check it directly.
        at_nyquist = complex(loop(-1.0))
        if at_nyquist.real < 0 and abs(at_nyquist.imag) <= 1e-9 * abs(at_nyquist):
            gms.append(-1.0 / at_nyquist.real)
    upper = min((g for g in gms if g > 1.0), default=math.inf)
    lower = max((g for g in gms if g < 1.0), default=0.0)
    crossings = [(float(p), float(w)) for p, w in zip(np.atleast_1d(pms), np.atleast_1d(wgcs))
                 if math.isfinite(p) and math.isfinite(w) and w > 0]
    pm, wgc = min(crossings, default=(math.inf, math.nan))
    # A phase margin p (deg) at w is used up by a delay of p/w (p taken in [0, 360): a negative margin is
    # reached by more delay going round once more).
    delay = min((math.radians(p % 360.0) / w for p, w in crossings), default=math.inf)
    poles = _poles(loop)
    radius = float(np.max(np.abs(poles))) if sampled else float(np.max(poles.real))
    stable = radius < 1.0 if sampled else radius < 0.0
    te = float(loop.dt) if sampled else None
    if not stable:
        tau = math.inf
    else:
        tau = -te / math.log(radius) if te else -1.0 / radius
    return LoopMargins(
        sample_time=te, gain_margin=upper, gain_margin_db=20 * math.log10(upper) if math.isfinite(upper) else math.inf,
        lower_gain_margin=lower, phase_margin_deg=pm, crossover_hz=wgc / (2 * math.pi),
        delay_margin_s=delay if stable else 0.0,
        delay_margin_samples=(delay if stable else 0.0) / te if te else math.nan,
        stable=bool(stable), pole_radius=radius, time_constant_s=tau, poles=tuple(complex(p) for p in poles))


def config_margins(plant_values: Mapping[str, object], controller_values: Mapping[str, object],
                   sample_times: Sequence[float | None]) -> list[LoopMargins]:
    """Margins of the loop of one (plant, controller) parameter set at each sample time (None: continuous)."""
    plant = plant_of(plant_values)
    return [loop_margins(open_loop(plant, controller_tf(controller_values, te))) for te in sample_times]


def scenario_margins(scenario: str, controller: str, overrides: Sequence[str] = (),
                     sample_time: float = 5e-5) -> list[LoopMargins]:
    """Margins of a study scenario's loop at Te, Te/10 and continuous (the scenario's own gains and mass)."""

    cfg = study_config(scenario, controller, list(overrides))
    plant_values, controller_values = cfg.physics()
    return config_margins(plant_values, controller_values, (sample_time, sample_time / 10, None))


def _fmt(value: float, digits: int = 3) -> str:
    return format_number(value, digits)


def sampling_label(te: float | None) -> str:
    """'Te = 50 us', 'Te = 5 us' or 'continuous'."""
    return "continuous" if te is None else f"Te = {te * 1e6:g} us"


def margins_rows(scenario: str, controller: str, margins: Sequence[LoopMargins]) -> list[str]:
    """Markdown table rows (see MARGINS_HEADER), one per sampling."""
    rows = []
    for m in margins:
        delay = f"{m.delay_margin_s * 1e6:.3g} us" + (f" ({m.delay_margin_samples:.2g} Te)"
                                                      if math.isfinite(m.delay_margin_samples) else "")
        if not math.isfinite(m.delay_margin_s):
            delay = "-"
        radius = (f"max abs z = {m.pole_radius:.6f}" if m.sample_time is not None
                  else f"max Re s = {m.pole_radius:.4g} /s")
        lower = f", down to x{_fmt(m.lower_gain_margin)}" if m.lower_gain_margin > 0 else ""
        rows.append(f"| {scenario} | {controller} | {sampling_label(m.sample_time)} | x{_fmt(m.gain_margin)} "
                    f"({_fmt(m.gain_margin_db)} dB){lower} | {_fmt(m.phase_margin_deg)} | {_fmt(m.crossover_hz)} | "
                    f"{delay} | {'stable' if m.stable else '**unstable**'} ({radius}) | "
                    f"{_fmt(m.time_constant_s * 1e3)} |")
    return rows


MARGINS_HEADER = ("| scenario | controller | sampling | gain margin | phase margin [deg] | crossover [Hz] | "
                  "delay margin | closed loop (poles) | slowest pole's time constant [ms] |\n"
                  + "|---" * 9 + "|")


def margins_table(scenarios: Sequence[str], controllers: Sequence[str] = ("pd", "rise_nn"),
                  overrides: Sequence[str] = ()) -> str:
    """Markdown table of every (scenario, controller) loop at Te, Te/10 and continuous."""
    lines = [MARGINS_HEADER]
    for scenario in scenarios:
        for controller in controllers:
            lines += margins_rows(scenario, controller, scenario_margins(scenario, controller, overrides))
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point: 0 ok, 1 bad input (one line on stderr)."""
    parser = argparse.ArgumentParser(prog="python -m hdd_tools.analysis.margins",
                                     description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--scenario", choices=STUDY_SCENARIOS, help="one scenario (default: all)")
    parser.add_argument("--controller", choices=LINEAR_CONTROLLERS, help="one controller (default: both)")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="[NODE:]NAME:=VALUE",
                        help="override applied to every loop (repeatable), e.g. rise.ks:=3000")
    parser.add_argument("--json", action="store_true", help="print JSON instead of Markdown")
    args = parser.parse_args(argv)
    scenarios = [args.scenario] if args.scenario else list(STUDY_SCENARIOS)
    controllers = [args.controller] if args.controller else list(LINEAR_CONTROLLERS)
    try:
        if args.json:
            out = [{"scenario": s, "controller": c,
                    "margins": [m.as_json() for m in scenario_margins(s, c, args.param)]}
                   for s in scenarios for c in controllers]
            print(json.dumps(out, indent=1))
        else:
            print(margins_table(scenarios, controllers, args.param), end="")
            if "rise_nn" in controllers:
                print(f"\n(RISE-NN: {NOT_LINEARISED}.)")
    except (ConfigError, MarginsError) as exc:
        print(f"margins: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
