"""What a sweep runs: the product of plant variations x parameter points x controllers x seeds.

A parameter point sets the continuous axes: the inertia error, LuGre parameters, and ``gain_scale``, one relative
factor on all of the controller's feedback gains. The points are either the grid (product of every axis's values)
or, with ``random``, that many points drawn uniformly in each axis's [min, max] by a seeded generator. Every run
is a controller type and a list of ``name:=value`` overrides (repr() of each float, so exact), so that
``build_run_config(scenario, controller, overrides=...)`` rebuilds it anywhere: in a Dask worker, or for a re-run
through the node graph.

Plant variations are named override sets (PLANT_VARIATIONS): ``paper``, the paper's LuGre VCM, and for the
scenario ``benchmark`` the HDD benchmark plant's variations ``nss_v<set>_<index>`` (resonance model x loop-gain
variation of parameter set 1 (30) or 2 (54)); VARIATION_GROUPS name them together (``nss_v1``, ``nss_v2``,
``nss``). On the benchmark plant the seed is ``benchmark.seed`` (every disturbance's stream), the controllers are
the benchmark's baseline, PD and RISE-NN with the study's gains (benchmark_study.GAINS), and the only axis is
``gain_scale`` (inertia and LuGre friction are the paper plant's).
"""
from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hdd_plant_pkg.benchmark import SAMPLE_TIME, SECTORS_PER_REVOLUTION, num_variations
from hdd_tools.engine.run_config import ConfigError, build_run_config, parse_override
from hdd_tools.analysis.pes import transient_samples

BENCHMARK_SCENARIO = "benchmark"
PARAMETER_SETS = (1, 2)


def benchmark_variation(parameter_set: int, index: int) -> str:
    """The name of variation ``index`` of the benchmark's parameter set (``nss_v1_07``)."""
    return f"nss_v{parameter_set}_{index:02d}"


# name -> the overrides that make that plant. "paper": the defaults (the paper's VCM with LuGre friction).
PLANT_VARIATIONS: dict[str, tuple[str, ...]] = {
    "paper": (),
    **{benchmark_variation(ps, i): ("plant_model:=hdd_benchmark", f"benchmark.parameter_set:={ps}",
                                    f"benchmark.variation:={i}")
       for ps in PARAMETER_SETS for i in range(num_variations(ps))},
}
VARIATION_GROUPS: dict[str, tuple[str, ...]] = {
    **{f"nss_v{ps}": tuple(benchmark_variation(ps, i) for i in range(num_variations(ps))) for ps in PARAMETER_SETS},
}
VARIATION_GROUPS["nss"] = tuple(v for ps in PARAMETER_SETS for v in VARIATION_GROUPS[f"nss_v{ps}"])


def expand_variations(names: Sequence[str]) -> tuple[str, ...]:
    """Names and group names (``nss_v1``, ``nss_v2``, ``nss``) -> variation names, in the order given."""
    out: list[str] = []
    for name in names:
        out.extend(VARIATION_GROUPS.get(name, (name,)))
    return tuple(out)


def variation_family(name: str) -> str:
    """Variations whose runs may share a batch (same plant size): ``paper``, or the parameter set ``nss_v1``."""
    return name.rsplit("_", 1)[0] if name.startswith("nss_v") else name


def variation_index(name: str) -> tuple[int, int] | None:
    """(parameter set, variation) of a benchmark variation's name, None for the paper plant."""
    if not name.startswith("nss_v"):
        return None
    ps, index = name[len("nss_v"):].split("_")
    return int(ps), int(index)


def seed_parameter(scenario: str) -> str:
    """The parameter a sweep's seed sets: the paper plant's noise.seed, the benchmark plant's benchmark.seed."""
    return "benchmark.seed" if scenario == BENCHMARK_SCENARIO else SEED_PARAMETER


def controller_types(scenario: str) -> tuple[str, ...]:
    """The controllers a sweep of ``scenario`` may run."""
    return ("benchmark_baseline", "pd", "rise_nn") if scenario == BENCHMARK_SCENARIO else ("pd", "rise_nn")


def controller_overrides(scenario: str, controller: str) -> tuple[str, ...]:
    """The controller's gains for ``scenario`` as overrides: the benchmark study's (PES-tuned) on the benchmark
    plant, none (the scenario file's) on the paper plant."""
    if scenario != BENCHMARK_SCENARIO or controller == "state_space":
        return ()
    from hdd_tools.experiments.benchmark_study import controller_values

    values = controller_values(controller)
    return tuple(f"{name}:={value!r}" for name, value in values.items() if name != "controller_type")


MIN_BENCHMARK_SAMPLES = transient_samples(SAMPLE_TIME) + 2 * SECTORS_PER_REVOLUTION
"""PES scoring needs two complete revolutions after the 10 ms transient."""

LUGRE_PARAMETERS = ("sigma0", "sigma1", "sigma2", "fs", "fc", "vs")
INERTIA_ERROR = "inertia_error"
GAIN_SCALE = "gain_scale"
# The feedback gains gain_scale multiplies (the paper's Table 1 gains of each law; the NN's adaptation is not one).
GAINS: dict[str, tuple[str, ...]] = {
    "pd": ("pd.kp", "pd.kd"),
    "rise_nn": ("rise.alpha1", "rise.alpha2", "rise.ks", "rise.beta1"),
}
SEED_PARAMETER = "noise.seed"
SEED_PARAMETERS = (SEED_PARAMETER, "benchmark.seed")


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
        allowed = controller_types(self.scenario)
        if self.scenario == BENCHMARK_SCENARIO:
            # not a default: its law is the file given as -p state_space.file:=... (docs/workbench.md)
            allowed = (*allowed, "state_space")
        for c in self.controllers:
            if c not in allowed:
                raise ConfigError(f"unknown controller {c!r} for scenario {self.scenario}, must be one of "
                                  f"{', '.join(allowed)}")
        benchmark = self.scenario == BENCHMARK_SCENARIO
        for v in self.plant_variations:
            if v not in PLANT_VARIATIONS:
                raise ConfigError(f"unknown plant variation {v!r}, must be paper, nss_v1, nss_v2, nss or "
                                  f"nss_v<set>_<index> (nss_v1_00..nss_v1_{num_variations(1) - 1}, "
                                  f"nss_v2_00..nss_v2_{num_variations(2) - 1})")
            if benchmark != (variation_index(v) is not None):
                raise ConfigError(f"plant variation {v!r} is not a plant of scenario {self.scenario}: the benchmark "
                                  "plant's variations (nss_*) go with --scenario benchmark, 'paper' with the "
                                  "paper's scenarios")
        names = [a.name for a in self.axes]
        if benchmark and set(names) - {GAIN_SCALE}:
            raise ConfigError(f"{', '.join(sorted(set(names) - {GAIN_SCALE}))}: parameters of the paper's LuGre "
                              "plant, not of the benchmark plant (its axes: plant variations, seeds, gain_scale)")
        if GAIN_SCALE in names and "benchmark_baseline" in self.controllers:
            raise ConfigError("gain_scale: benchmark_baseline has no gains to scale (its PID and notches are the "
                              "benchmark's); sweep gain_scale with --controllers pd,rise_nn")
        if len(set(names)) != len(names):
            raise ConfigError(f"an axis is given twice: {', '.join(names)}")
        if self.random < 0:
            raise ConfigError(f"random: {self.random} points, must be >= 0")
        if self.random and not self.axes:
            raise ConfigError("random sampling needs an axis to sample (--inertia-error, --lugre or --gain-scale)")
        swept = {*names, seed_parameter(self.scenario)}
        by_variation = {parse_override(o)[1] for v in self.plant_variations for o in PLANT_VARIATIONS[v]}
        for text in self.overrides:
            _, name, _ = parse_override(text)
            if name in swept:
                raise ConfigError(f"-p {text!r}: {name} is an axis of the sweep")
            if name in by_variation:
                raise ConfigError(f"-p {text!r}: {name} is set by the plant variations (--plant-variations)")
            if name == "controller_type":
                raise ConfigError(f"-p {text!r}: choose the controllers with --controllers")
        for axis in self.axes:
            if axis.name == GAIN_SCALE and min(axis.values) < 0:
                raise ConfigError(f"gain_scale: factors must be >= 0, got {min(axis.values):g}")
        # The variations of a family differ only in benchmark.variation (range-checked by its spec): its first
        # and last stand for all of them.
        families: dict[str, list[str]] = {}
        for v in self.plant_variations:
            families.setdefault(variation_family(v), []).append(v)
        for variation in dict.fromkeys(v for group in families.values() for v in (group[0], group[-1])):
            for controller in self.controllers:
                for axis in self.axes:  # each axis at its extremes, the others at their first value
                    for value in axis.bounds:
                        point = {a.name: a.values[0] for a in self.axes} | {axis.name: value}
                        build_run_config(self.scenario, controller,
                                         overrides=list(self.run_overrides(variation, controller, point, 0)))
                if not self.axes:
                    build_run_config(self.scenario, controller, overrides=list(
                        self.run_overrides(variation, controller, {}, 0)))
        if benchmark:
            n = build_run_config(self.scenario, self.controllers[0], overrides=list(self.fixed_overrides(
                self.plant_variations[0], self.controllers[0]))).num_samples
            if n < MIN_BENCHMARK_SAMPLES:
                raise ConfigError(f"num_samples {n}: PES scoring needs at least {MIN_BENCHMARK_SAMPLES} samples (the "
                                  f"10 ms transient and 2 revolutions of {SECTORS_PER_REVOLUTION})")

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
            cfg = build_run_config(self.scenario, controller, overrides=list(self.fixed_overrides(variation,
                                                                                                  controller)))
            self._base[key] = {g: float(cfg.controller[g]) for g in GAINS[controller]}  # type: ignore[arg-type]
        return self._base[key]

    def fixed_overrides(self, variation: str, controller: str) -> tuple[str, ...]:
        """What every run of (variation, controller) has: the controller's gains for the scenario, then -p (so a
        -p wins), then the variation's."""
        return (*controller_overrides(self.scenario, controller), *self.overrides, *PLANT_VARIATIONS[variation])

    def run_overrides(self, variation: str, controller: str, point: dict[str, float], seed: int) -> tuple[str, ...]:
        out = list(self.fixed_overrides(variation, controller))
        for name, value in point.items():
            if name == GAIN_SCALE:
                out += [f"{g}:={base * value!r}" for g, base in self.base_gains(variation, controller).items()]
            else:
                out.append(f"{name}:={value!r}")
        out.append(f"{seed_parameter(self.scenario)}:={seed}")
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
    """A run's overrides without its trailing seed (runs that differ only by seed share a config)."""
    if not overrides or not overrides[-1].startswith(tuple(f"{name}:=" for name in SEED_PARAMETERS)):
        raise ValueError(f"a sweep run's overrides end with {' or '.join(SEED_PARAMETERS)}:=..., got "
                         f"{list(overrides)[-1:]}")
    return tuple(overrides[:-1])
