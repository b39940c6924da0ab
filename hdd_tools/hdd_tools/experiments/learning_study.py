"""Does the NN feedforward earn its place? The learning study's grid, its runs and their summary (no rclpy).

Three parts, every run a learning curve (learning_curves.simulate_learning) of ``periods`` periods:

1. ``sweep``: on the paper's LuGre friction, every task (learning_tasks.TASKS) with the NN off, the tuned NN, and a
   one-at-a-time sweep of nn.K, nn.kappa, nn.width and nn.neurons around a learning base (K = 1e8,
   kappa = 1e-8: the leakage's time constant 1/(K kappa) = 1 s, 100 periods of the paper's sine), ``seeds`` noise
   seeds each (the whole sweep on FULL_SWEEP_TASKS; off, tuned and base on stribeck_2vs).
2. ``friction``: the friction changed away from the paper's (learning_tasks.FRICTIONS); RISE alone, RISE + the
   base NN, RISE + each ideal feedforward (learning_curves.FEEDFORWARDS), the tuned PD alone
   and with the inverse-dynamics feedforward; ``friction_seeds`` seeds.
3. ``stability``: nn.K from 1e6 to 1e12 with and without leakage (kappa = 1e-8 and 0), ``friction_seeds`` seeds,
   on the paper's sine and fast_track:
   the weights' norm period by period, and where it drifts or diverges.

The summary of a configuration is over its seeds: the mean and the 95 % Student-t interval of the late RMS error
(mean of the per-period RMS over the last ``late`` periods), of the early one (periods 2-11: the first period is
the start-up), of the late peak |e|, and of the change against RISE alone with the same seed (paired), in %.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hdd_tools.experiments.learning_curves import LearningCurves, mean_interval, simulate_learning
from hdd_tools.experiments.learning_tasks import FRICTIONS, TASKS, Task, run_values, tuned_pd, tuned_rise_nn

BASE_NN = {"nn.K": 1e8, "nn.kappa": 1e-8}
UNSTABLE_FACTOR = 10.0  # a seed whose late RMS error is over 10 x RISE alone's (or not finite) is unstable
# Tasks of part 1's whole parameter sweep; the others (stribeck_2vs, 2.5 times as many samples as fast_track) run
# NN off, tuned and base only, which keeps the default study to a few minutes on 2 cores.
FULL_SWEEP_TASKS = ("paper_sine", "fast_track", "stribeck_10vs")


@dataclass(frozen=True, slots=True)
class Config:
    """One controller configuration: name, controller overrides (on the tuned RISE-NN gains unless ``pd``), ideal
    feedforward (learning_curves.FEEDFORWARDS)."""

    name: str
    overrides: dict[str, object] = field(default_factory=dict)
    feedforward: str = "none"
    pd: bool = False

    def controller(self) -> dict[str, object]:
        return {**(tuned_pd() if self.pd else tuned_rise_nn()), **self.overrides}


NN_OFF = Config("rise", {"nn.enabled": False})
NN_TUNED = Config("rise+nn tuned")
NN_BASE = Config("rise+nn base", dict(BASE_NN))


def sweep_configs() -> list[Config]:
    """Part 1: NN off, tuned, base, and one parameter at a time around the base."""
    out = [NN_OFF, NN_TUNED, NN_BASE]
    out += [Config(f"K={k:g}", {**BASE_NN, "nn.K": k}) for k in (1e6, 1e7, 1e9)]
    out += [Config(f"kappa={x:g}", {**BASE_NN, "nn.kappa": x}) for x in (0.0, 1e-9, 1e-7, 1e-6)]
    out += [Config(f"width={w:g}", {**BASE_NN, "nn.width": w}) for w in (0.3, 1.0)]
    out += [Config(f"neurons={n}", {**BASE_NN, "nn.neurons": n}) for n in (2, 4)]
    return out


def friction_configs() -> list[Config]:
    """Part 2: RISE alone, with the NN (tuned, base), with each ideal feedforward; tuned PD alone and with the
    inverse dynamics."""
    return [NN_OFF, NN_BASE,
            Config("rise+ff static", {"nn.enabled": False}, "static"),
            Config("rise+ff dynamic", {"nn.enabled": False}, "dynamic"),
            Config("rise+ff inverse", {"nn.enabled": False}, "inverse"),
            Config("pd", pd=True), Config("pd+ff inverse", pd=True, feedforward="inverse")]


STABILITY_K = (1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12)
STABILITY_TASKS = ("paper_sine", "fast_track")
STABILITY_KAPPA = (0.0, 1e-8)


def stability_configs() -> list[Config]:
    """Part 3: nn.K x nn.kappa (with and without leakage), plus RISE alone for the paired change."""
    return [NN_OFF] + [Config(f"K={k:g} kappa={x:g}", {**BASE_NN, "nn.K": k, "nn.kappa": x})
                       for x in STABILITY_KAPPA for k in STABILITY_K]


@dataclass(slots=True)
class StudySize:
    """How much to run: periods per run, seeds of part 1, seeds of parts 2-3, periods averaged as 'late'."""

    periods: int = 500
    seeds: int = 20
    friction_seeds: int = 4
    late: int = 50
    tasks: tuple[str, ...] = tuple(TASKS)


@dataclass(slots=True)
class Cell:
    """One (part, task, friction, config): its curves (rows = seeds) and the seconds they took."""

    part: str
    task: str
    friction: str
    config: Config
    curves: LearningCurves
    seconds: float


def run_cells(part: str, configs: list[Config], frictions: list[str], seeds: int, size: StudySize,
              workers: int, tasks: tuple[str, ...] | None = None,
              progress: Callable[[str], None] = print) -> list[Cell]:
    """Run every task x friction x config x seed of a part; one batch per (task, NN size)."""
    cells: list[Cell] = []
    for task_name in tasks if tasks is not None else size.tasks:
        task = TASKS[task_name]
        groups: dict[int, list[tuple[str, Config]]] = {}
        for friction in frictions:
            for cfg in configs:
                neurons = int(cfg.controller().get("nn.neurons", 3))  # type: ignore[call-overload]
                groups.setdefault(neurons, []).append((friction, cfg))
        for group in groups.values():
            t0 = time.perf_counter()
            runs, ffs = [], []
            for friction, cfg in group:
                ctrl = cfg.controller()
                for seed in range(1, seeds + 1):
                    runs.append(run_values(task, ctrl, FRICTIONS[friction], seed, size.periods))
                    ffs.append(cfg.feedforward)
            curves = simulate_learning(runs, size.periods, task.period_samples, ffs, workers)
            dt = time.perf_counter() - t0
            for j, (friction, cfg) in enumerate(group):
                rows = slice(j * seeds, (j + 1) * seeds)
                cells.append(Cell(part, task_name, friction, cfg, _rows(curves, rows), dt / len(group)))
            progress(f"[learning] {part} {task_name}: {len(runs)} runs x {size.periods * task.period_samples} "
                     f"samples in {dt:.1f} s")
    return cells


def _rows(c: LearningCurves, rows: slice) -> LearningCurves:
    return LearningCurves(c.rms[rows], c.peak[rows], c.weight_norm[rows], c.f_hat_peak[rows], c.u_rms[rows],
                          c.diverged_at[rows], c.period_samples)


def run_study(size: StudySize, workers: int = 2, progress: Callable[[str], None] = print) -> list[Cell]:
    """The three parts."""
    full = tuple(t for t in size.tasks if t in FULL_SWEEP_TASKS)
    rest = tuple(t for t in size.tasks if t not in FULL_SWEEP_TASKS)
    cells = run_cells("sweep", sweep_configs(), ["paper"], size.seeds, size, workers, full, progress)
    cells += run_cells("sweep", sweep_configs()[:3], ["paper"], size.seeds, size, workers, rest, progress)
    cells += run_cells("friction", friction_configs(), list(FRICTIONS), size.friction_seeds, size, workers,
                       progress=progress)
    cells += run_cells("stability", stability_configs(), ["paper"], size.friction_seeds, size, workers,
                       tuple(t for t in STABILITY_TASKS if t in size.tasks), progress)
    return cells


def _late(values: np.ndarray, late: int) -> np.ndarray:
    """Per seed: the mean over the last ``late`` periods (NaN for a diverged seed)."""
    return np.mean(values[:, -late:], axis=1)


def _early(values: np.ndarray) -> np.ndarray:
    return np.mean(values[:, 1:min(11, values.shape[1])], axis=1)


def interval(values: np.ndarray) -> dict[str, float]:
    """{'mean', 'ci95'} over seeds; a diverged seed (NaN) makes both NaN."""
    mean, half = mean_interval(values)
    return {"mean": float(mean), "ci95": float(half)}


def summarize(cells: list[Cell], size: StudySize) -> list[dict[str, object]]:
    """One row per cell: the late/early RMS, late peak, paired change against RISE alone (same part, task,
    friction, seeds), weights' norm (mid-run and end), peak |F_hat| late, divergences."""
    reference = {(c.part, c.task, c.friction): c for c in cells if c.config.name == NN_OFF.name}
    rows: list[dict[str, object]] = []
    late = min(size.late, max(1, size.periods // 2))
    for c in cells:
        cv = c.curves
        ref = reference[(c.part, c.task, c.friction)].curves
        late_rms = _late(cv.rms, late)
        ref_late = _late(ref.rms, late)
        late_peak = _late(cv.peak, late)
        ref_peak = _late(ref.peak, late)
        mid = cv.periods // 2 - 1
        w_end = cv.weight_norm[:, -1]
        w_mid = cv.weight_norm[:, mid]
        f_mid = cv.f_hat_peak[:, mid]
        rows.append({
            "part": c.part, "task": c.task, "friction": c.friction, "config": c.config.name,
            "overrides": {k: v for k, v in c.config.overrides.items()}, "feedforward": c.config.feedforward,
            "controller": "pd" if c.config.pd else "rise_nn", "seeds": int(cv.rms.shape[0]),
            "late_rms_nm": interval(late_rms * 1e9), "early_rms_nm": interval(_early(cv.rms) * 1e9),
            "late_peak_nm": interval(late_peak * 1e9),
            "change_late_rms_pct": interval(100.0 * (late_rms - ref_late) / ref_late),
            "change_late_peak_pct": interval(100.0 * (late_peak - ref_peak) / ref_peak),
            "weight_norm_mid": interval(w_mid), "weight_norm_end": interval(w_end),
            "weight_growth_second_half": interval(w_end / np.where(w_mid > 0, w_mid, np.nan))
            if np.all(w_mid > 0) else {"mean": math.nan, "ci95": math.nan},
            "late_f_hat_peak_v": interval(_late(cv.f_hat_peak, late)),
            "f_hat_growth_second_half": interval(cv.f_hat_peak[:, -1] / np.where(f_mid > 0, f_mid, np.nan))
            if np.all(f_mid > 0) else {"mean": math.nan, "ci95": math.nan},
            "late_u_rms_v": interval(_late(cv.u_rms, late)),
            "diverged": int(np.sum(cv.diverged_at >= 0)),
            "unstable": int(np.sum(~(late_rms <= UNSTABLE_FACTOR * ref_late))),
            "late_rms_ratio": interval(late_rms / ref_late),
            "periods_to_90pct": periods_to_fraction(cv.rms, ref.rms, 0.9),
            "seconds": round(c.seconds, 2),
        })
    return rows


def periods_to_fraction(rms: np.ndarray, reference: np.ndarray, fraction: float) -> int | None:
    """The first period from which the seed-mean error change against ``reference`` stays within
    (1 - fraction) of its final (late) change: how fast the NN learns. None when there is no change to learn
    (a final change below 1 % of the reference) or a seed diverged."""
    if np.isnan(rms).any():
        return None
    diff = np.mean(rms, axis=0) - np.mean(reference, axis=0)
    final = float(np.mean(diff[-max(1, len(diff) // 10):]))
    if abs(final) < 0.01 * float(np.mean(reference[:, -1])):
        return None
    reached = np.abs(diff - final) <= (1.0 - fraction) * abs(final)
    outside = np.nonzero(~reached)[0]
    return 0 if outside.size == 0 else int(outside[-1] + 1)


def task_table() -> list[Task]:
    return list(TASKS.values())
