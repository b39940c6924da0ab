"""What a sweep runs: the product of plant variations x parameter points x controllers x seeds.

A parameter point sets the continuous axes: the inertia error, LuGre parameters, and ``gain_scale``, one relative
factor on all of the controller's feedback gains. The points are either the grid (product of every axis's values)
or, with ``random``, that many points drawn uniformly in each axis's [min, max] by a seeded generator. Every run
is a controller type and a list of ``name:=value`` overrides (repr() of each float, so exact), so that
``build_run_config(scenario, controller, overrides=...)`` rebuilds it anywhere: in a Dask worker, or for a re-run
through the node graph.

Plant variations are named override sets (PLANT_VARIATIONS). Today there is one, the paper's LuGre VCM; a second
plant model (e.g. the HDD benchmark's resonance models x loop-gain variation) adds entries there and the rest of
the sweep is unchanged.
"""
from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hdd_tools.engine.run_config import ConfigError, build_run_config, parse_override

# name -> the overrides that make that plant. "paper": the defaults (the paper's VCM with LuGre friction).
PLANT_VARIATIONS: dict[str, tuple[str, ...]] = {"paper": ()}

LUGRE_PARAMETERS = ("sigma0", "sigma1", "sigma2", "fs", "fc", "vs")
INERTIA_ERROR = "inertia_error"
GAIN_SCALE = "gain_scale"
# The feedback gains gain_scale multiplies (the paper's Table 1 gains of each law; the NN's adaptation is not one).
GAINS: dict[str, tuple[str, ...]] = {
    "pd": ("pd.kp", "pd.kd"),
    "rise_nn": ("rise.alpha1", "rise.alpha2", "rise.ks", "rise.beta1"),
}
SEED_PARAMETER = "noise.seed"


@dataclass(frozen=True)
class Axis:
    """One continuous axis: a column name (inertia_error, lugre.fs, gain_scale) and its grid values."""

    name: str
    values: tuple[float, ...]

    @property
    def bounds(self) -> tuple[float, float]:
        return min(self.values), max(self.values)


def parse_axis(name: str, text: str) -> Axis:
    """``start:stop:count`` (evenly spaced, both ends included), ``start:stop`` (the two ends: the bounds of a random
    sample), ``a,b,c`` or one value."""
    where = f"{name} {text!r}"
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) not in (2, 3):
                raise ConfigError(f"{where}: expected start:stop:count or start:stop")
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2]) if len(parts) == 3 else 2
            if count < 1:
                raise ConfigError(f"{where}: count must be >= 1")
            # 12 significant digits: -0.5:0.8:5 gives 0.15 (as typed), not linspace's 0.15000000000000002
            values = tuple(float(f"{v:.12g}") for v in np.linspace(start, stop, count))
        else:
            values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"{where}: expected start:stop:count, start:stop, a,b,c or a number") from None
    if not all(np.isfinite(values)):
        raise ConfigError(f"{where}: values must be finite")
    return Axis(name, values)


def parse_seeds(text: str) -> tuple[int, ...]:
    """``N`` (seeds 1..N), ``a:b`` (a..b) or ``a,b,c``."""
    try:
        if "," in text:
            seeds = tuple(int(s) for s in text.split(","))
        elif ":" in text:
            a, b = (int(s) for s in text.split(":"))
            seeds = tuple(range(a, b + 1))
        else:
            seeds = tuple(range(1, int(text) + 1))
    except ValueError:
        raise ConfigError(f"seeds {text!r}: expected N (seeds 1..N), a:b or a,b,c (integers)") from None
    if not seeds:
        raise ConfigError(f"seeds {text!r}: no seed")
    if min(seeds) < 0:
        raise ConfigError(f"seeds {text!r}: seeds must be >= 0")
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"seeds {text!r}: a seed appears twice")
    return seeds


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its row, the value of every axis, and the overrides that build it."""

    row: int
    plant_variation: str
    controller: str
    seed: int
    point: tuple[tuple[str, float], ...]  # (axis name, value) in the plan's axis order
    overrides: tuple[str, ...]  # the common overrides, the variation's, the point's, then noise.seed last


def axis_order(name: str) -> int:
    """Canonical axis order (so a sweep does not depend on the order of the command-line options)."""
    names = [INERTIA_ERROR, *(f"lugre.{p}" for p in LUGRE_PARAMETERS), GAIN_SCALE]
    return names.index(name)


@dataclass(frozen=True)
class SweepPlan:
    scenario: str = "step"
    controllers: tuple[str, ...] = ("pd", "rise_nn")
    seeds: tuple[int, ...] = (1,)
    plant_variations: tuple[str, ...] = ("paper",)
    axes: tuple[Axis, ...] = ()
    random: int = 0  # 0: the grid of the axes; N > 0: N random points
    random_seed: int = 0
    overrides: tuple[str, ...] = ()  # for every run (-p name:=value)
    _base: dict = field(default_factory=dict, compare=False, repr=False)  # (variation, controller) -> gains

    def __post_init__(self) -> None:
        object.__setattr__(self, "axes", tuple(sorted(self.axes, key=lambda a: axis_order(a.name))))
        self.check()

    def check(self) -> None:
        """ConfigError (one line) for a plan that cannot run; every axis's extremes are built once."""
        for name, seq in (("controllers", self.controllers), ("plant variations", self.plant_variations)):
            if not seq:
                raise ConfigError(f"no {name}")
            if len(set(seq)) != len(seq):
                raise ConfigError(f"{name}: {', '.join(seq)}: one appears twice")
        for c in self.controllers:
            if c not in GAINS:
                raise ConfigError(f"unknown controller {c!r}, must be one of {', '.join(GAINS)}")
        for v in self.plant_variations:
            if v not in PLANT_VARIATIONS:
                raise ConfigError(f"unknown plant variation {v!r}, must be one of {', '.join(PLANT_VARIATIONS)}")
        names = [a.name for a in self.axes]
        if len(set(names)) != len(names):
            raise ConfigError(f"an axis is given twice: {', '.join(names)}")
        if self.random < 0:
            raise ConfigError(f"random: {self.random} points, must be >= 0")
        if self.random and not self.axes:
            raise ConfigError("random sampling needs an axis to sample (--inertia-error, --lugre or --gain-scale)")
        swept = {*names, SEED_PARAMETER}
        for text in self.overrides:
            _, name, _ = parse_override(text)
            if name in swept:
                raise ConfigError(f"-p {text!r}: {name} is an axis of the sweep")
            if name == "controller_type":
                raise ConfigError(f"-p {text!r}: choose the controllers with --controllers")
        for axis in self.axes:
            if axis.name == GAIN_SCALE and min(axis.values) < 0:
                raise ConfigError(f"gain_scale: factors must be >= 0, got {min(axis.values):g}")
        for variation in self.plant_variations:
            for controller in self.controllers:
                for axis in self.axes:  # each axis at its extremes, the others at their first value
                    for value in axis.bounds:
                        point = {a.name: a.values[0] for a in self.axes} | {axis.name: value}
                        build_run_config(self.scenario, controller,
                                         overrides=list(self.run_overrides(variation, controller, point, 0)))
                if not self.axes:
                    build_run_config(self.scenario, controller, overrides=list(
                        self.run_overrides(variation, controller, {}, 0)))

    def points(self) -> list[dict[str, float]]:
        """The parameter points: the grid, or ``random`` uniform draws (axis by axis, in canonical order)."""
        if self.random:
            rng = np.random.default_rng(self.random_seed)
            draws = [rng.uniform(*a.bounds, self.random) for a in self.axes]
            return [{a.name: float(d[i]) for a, d in zip(self.axes, draws)} for i in range(self.random)]
        return [dict(zip((a.name for a in self.axes), values))
                for values in itertools.product(*(a.values for a in self.axes))]

    def base_gains(self, variation: str, controller: str) -> dict[str, float]:
        key = (variation, controller)
        if key not in self._base:
            cfg = build_run_config(self.scenario, controller,
                                   overrides=[*self.overrides, *PLANT_VARIATIONS[variation]])
            self._base[key] = {g: float(cfg.controller[g]) for g in GAINS[controller]}  # type: ignore[arg-type]
        return self._base[key]

    def run_overrides(self, variation: str, controller: str, point: dict[str, float], seed: int) -> tuple[str, ...]:
        out = [*self.overrides, *PLANT_VARIATIONS[variation]]
        for name, value in point.items():
            if name == GAIN_SCALE:
                out += [f"{g}:={base * value!r}" for g, base in self.base_gains(variation, controller).items()]
            else:
                out.append(f"{name}:={value!r}")
        out.append(f"{SEED_PARAMETER}:={seed}")
        return tuple(out)

    def runs(self) -> list[RunSpec]:
        """Every run, in row order: variation, then point, then controller, then seed."""
        specs = []
        points = self.points()
        for variation in self.plant_variations:
            for point in points:
                for controller in self.controllers:
                    for seed in self.seeds:
                        specs.append(RunSpec(len(specs), variation, controller, seed, tuple(point.items()),
                                             self.run_overrides(variation, controller, point, seed)))
        return specs

    def describe(self) -> dict[str, object]:
        """The plan as plain data (stored in the results file)."""
        return {"scenario": self.scenario, "controllers": list(self.controllers), "seeds": list(self.seeds),
                "plant_variations": list(self.plant_variations),
                "axes": {a.name: list(a.values) for a in self.axes}, "random": self.random,
                "random_seed": self.random_seed, "overrides": list(self.overrides)}


def seedless(overrides: Sequence[str]) -> tuple[str, ...]:
    """A run's overrides without its trailing noise.seed (runs that differ only by seed share a config)."""
    if not overrides or not overrides[-1].startswith(f"{SEED_PARAMETER}:="):
        raise ValueError(f"a sweep run's overrides end with {SEED_PARAMETER}:=..., got {list(overrides)[-1:]}")
    return tuple(overrides[:-1])
