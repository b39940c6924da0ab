"""The learning study's figures and report (docs/results/learning/): from the cells of learning_study.run_study.

Figures: learning curves (per-period RMS error, seed mean and 95 % band) per task; the weights' norm per period
over nn.K with and without leakage; the late error per friction and controller. The report's tables are the
summary rows; its verdict quotes them, naming the rows (part / task / friction / config) each claim rests on.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only
import matplotlib.pyplot as plt
import numpy as np

from hdd_tools.experiments.learning_curves import mean_interval
from hdd_tools.experiments.learning_study import (BASE_NN, FULL_SWEEP_TASKS, NN_BASE, NN_OFF, NN_TUNED, UNSTABLE_FACTOR,
                                                 STABILITY_K, STABILITY_KAPPA, Cell, StudySize)
from hdd_tools.experiments.learning_tasks import FRICTION_TEXT, FRICTIONS, TASKS, VS, tuned_pd, tuned_rise_nn

Row = Mapping[str, object]


def _find(rows: Sequence[Row], part: str, task: str, config: str, friction: str = "paper") -> Row | None:
    for r in rows:
        if r["part"] == part and r["task"] == task and r["config"] == config and r["friction"] == friction:
            return r
    return None


def _v(row: Row | None, key: str) -> tuple[float, float]:
    if row is None:
        return math.nan, math.nan
    d = row[key]
    return float(d["mean"]), float(d["ci95"])


def _pm(row: Row | None, key: str, digits: int = 3) -> str:
    m, h = _v(row, key)
    if math.isnan(m):
        return "diverged" if row is not None and row.get("diverged") else "-"
    return f"{m:.{digits}g} ± {h:.2g}"


def _pct(row: Row | None, key: str = "change_late_rms_pct") -> str:
    m, h = _v(row, key)
    if math.isnan(m):
        return "diverged" if row is not None and row.get("diverged") else "-"
    return f"{m:+.2f} % [{m - h:+.2f}, {m + h:+.2f}]"


def _significant(row: Row | None, key: str = "change_late_rms_pct") -> bool:
    m, h = _v(row, key)
    return not math.isnan(m) and abs(m) > h


# --- figures ---------------------------------------------------------------------------------------------------

def _band(ax, curves: np.ndarray, label: str, colour: str, style: str = "-") -> None:
    x = np.arange(1, curves.shape[1] + 1)
    if curves.shape[0] > 1:
        mean, half = mean_interval(curves * 1e9)
    else:
        mean, half = curves[0] * 1e9, np.zeros(curves.shape[1])
    ax.plot(x, mean, style, color=colour, label=label, lw=1.2)
    ax.fill_between(x, mean - half, mean + half, color=colour, alpha=0.25, lw=0)


def learning_curve_figure(cells: Sequence[Cell], rows: Sequence[Row], path: Path) -> None:
    """Per task: RMS error per period for RISE alone, the tuned NN, the base NN, the sweep's best, and the ideal
    inverse-dynamics feedforward (part 2, paper friction)."""
    tasks = [t for t in TASKS if any(c.task == t for c in cells)]
    fig, axes = plt.subplots(len(tasks), 1, figsize=(8.5, 2.6 * len(tasks)), squeeze=False)
    for ax, task in zip(axes[:, 0], tasks):
        sweep = {c.config.name: c for c in cells if c.part == "sweep" and c.task == task}
        best = _best_sweep(rows, task)
        shown = [(NN_OFF.name, "RISE alone (NN off)", "black", "-"), (NN_TUNED.name, "RISE + NN, tuned", "tab:orange", "--"),
                 (NN_BASE.name, f"RISE + NN, K={BASE_NN['nn.K']:g} kappa={BASE_NN['nn.kappa']:g}", "tab:blue", "-")]
        if best is not None and best not in (NN_BASE.name, NN_TUNED.name, NN_OFF.name):
            shown.append((best, f"RISE + NN, {best} (best of the sweep)", "tab:green", "-"))
        for name, label, colour, style in shown:
            if name in sweep:
                _band(ax, sweep[name].curves.rms, label, colour, style)
        inv = [c for c in cells if c.part == "friction" and c.task == task and c.friction == "paper"
               and c.config.name == "rise+ff inverse"]
        if inv:
            _band(ax, inv[0].curves.rms, "RISE + ideal inverse-dynamics FF", "tab:red", ":")
        ax.set_yscale("log")
        ax.set_xscale("log")
        ax.set_title(f"{task}: {TASKS[task].description}", fontsize=9)
        ax.set_ylabel("RMS error per period [nm]", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("period")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def weights_figure(cells: Sequence[Cell], path: Path) -> None:
    """The weights' norm per period, nn.K x nn.kappa (part 3), one panel per task."""
    tasks = [t for t in TASKS if any(c.part == "stability" and c.task == t for c in cells)]
    if not tasks:
        return
    fig, axes = plt.subplots(1, len(tasks), figsize=(5.2 * len(tasks), 3.8), squeeze=False)
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(STABILITY_K)))
    for ax, task in zip(axes[0], tasks):
        for kappa, style in zip(STABILITY_KAPPA, ("-", "--")):
            for k, colour in zip(STABILITY_K, colours):
                name = f"K={k:g} kappa={kappa:g}"
                match = [c for c in cells if c.part == "stability" and c.task == task and c.config.name == name]
                if not match:
                    continue
                w = match[0].curves.weight_norm
                x = np.arange(1, w.shape[1] + 1)
                ax.plot(x, np.nanmean(w, axis=0), style, color=colour, lw=1.2, label=name)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{task}: ||W|| at the end of each period (solid: kappa = 0)", fontsize=9)
        ax.set_xlabel("period")
        ax.set_ylabel("||W||")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


FRICTION_CONTROLLERS = ("rise", "rise+nn base", "rise+ff static", "rise+ff dynamic", "rise+ff inverse", "pd",
                        "pd+ff inverse")


def friction_figure(rows: Sequence[Row], path: Path) -> None:
    """Late RMS error per friction (groups) and controller (bars), one panel per task."""
    tasks = [t for t in TASKS if any(r["part"] == "friction" and r["task"] == t for r in rows)]
    if not tasks:
        return
    fig, axes = plt.subplots(len(tasks), 1, figsize=(9, 2.5 * len(tasks)), squeeze=False)
    width = 0.8 / len(FRICTION_CONTROLLERS)
    colours = plt.cm.tab10(np.arange(len(FRICTION_CONTROLLERS)))
    for ax, task in zip(axes[:, 0], tasks):
        for j, (name, colour) in enumerate(zip(FRICTION_CONTROLLERS, colours)):
            means, halves = [], []
            for fr in FRICTIONS:
                m, h = _v(_find(rows, "friction", task, name, fr), "late_rms_nm")
                means.append(m)
                halves.append(h)
            x = np.arange(len(FRICTIONS)) + (j - len(FRICTION_CONTROLLERS) / 2 + 0.5) * width
            ax.bar(x, means, width, yerr=halves, color=colour, label=name)
        ax.set_yscale("log")
        ax.set_xticks(np.arange(len(FRICTIONS)))
        ax.set_xticklabels(list(FRICTIONS), fontsize=7)
        ax.set_ylabel("late RMS error [nm]", fontsize=8)
        ax.set_title(task, fontsize=9)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, ncol=len(FRICTION_CONTROLLERS), loc="upper center")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- report ----------------------------------------------------------------------------------------------------

def _best_sweep(rows: Sequence[Row], task: str) -> str | None:
    """The part-1 config with the lowest mean late RMS error on ``task`` (finite, NN on)."""
    best, value = None, math.inf
    for r in rows:
        if r["part"] == "sweep" and r["task"] == task and r["config"] != NN_OFF.name:
            m, _ = _v(r, "late_rms_nm")
            if not math.isnan(m) and m < value:
                best, value = str(r["config"]), m
    return best


def _sweep_table(rows: Sequence[Row]) -> list[str]:
    out = ["| task | config | late RMS [nm] | change vs RISE alone (RMS) | change (peak) | early RMS [nm] | "
           "periods to 90 % of the change | ||W|| end | peak abs F_hat late [V] |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["part"] != "sweep":
            continue
        p90 = r["periods_to_90pct"]
        out.append(f"| {r['task']} | {r['config']} | {_pm(r, 'late_rms_nm', 4)} | {_pct(r)} | "
                   f"{_pct(r, 'change_late_peak_pct')} | {_pm(r, 'early_rms_nm')} | {'-' if p90 is None else p90} | "
                   f"{_pm(r, 'weight_norm_end')} | {_pm(r, 'late_f_hat_peak_v')} |")
    return out


def _friction_table(rows: Sequence[Row]) -> list[str]:
    out = ["| task | friction | " + " | ".join(FRICTION_CONTROLLERS) + " |",
           "|---|---|" + "---|" * len(FRICTION_CONTROLLERS)]
    for task in TASKS:
        for fr in FRICTIONS:
            cells = [_find(rows, "friction", task, name, fr) for name in FRICTION_CONTROLLERS]
            if all(c is None for c in cells):
                continue
            out.append(f"| {task} | {fr} | " + " | ".join(_pm(c, "late_rms_nm") for c in cells) + " |")
    return out


def _stability_table(rows: Sequence[Row]) -> list[str]:
    out = ["| task | nn.K | nn.kappa | leak time 1/(K kappa) | ||W|| mid-run | ||W|| end | growth over the 2nd half | "
           "change vs RISE alone | peak abs F_hat late [V] | diverged seeds |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["part"] != "stability" or r["config"] == NN_OFF.name:
            continue
        ov = r["overrides"]
        k, kappa = float(ov["nn.K"]), float(ov["nn.kappa"])
        leak = "none" if kappa == 0.0 else f"{1.0 / (k * kappa):.3g} s"
        out.append(f"| {r['task']} | {k:g} | {kappa:g} | {leak} | {_pm(r, 'weight_norm_mid')} | "
                   f"{_pm(r, 'weight_norm_end')} | {_pm(r, 'weight_growth_second_half')} | {_pct(r)} | "
                   f"{_pm(r, 'late_f_hat_peak_v')} | {r['diverged']} |")
    return out


def _word(row: Row | None) -> str:
    """'helps' / 'hurts' / 'does nothing' for a change whose interval excludes 0 (or not)."""
    m, _ = _v(row, "change_late_rms_pct")
    if row is not None and row.get("diverged"):
        return "diverges"
    if not _significant(row) or abs(m) < 0.5:
        return "does nothing"
    return "helps" if m < 0 else "hurts"


def _p90(row: Row | None) -> str:
    if row is None or row.get("periods_to_90pct") is None:
        return "-"
    return str(row["periods_to_90pct"])


def _join_configs(rows: Sequence[Row]) -> str:
    return ", ".join(f"`{r['config']}` {_pct(r)}" for r in rows)


def _late(row: Row | None) -> float:
    return _v(row, "late_rms_nm")[0]


def _verdict(rows: Sequence[Row], size: StudySize) -> list[str]:
    """The verdict's sentences, each with the numbers and the rows it rests on (the words follow the numbers)."""
    lines: list[str] = []
    tuned = tuned_rise_nn()
    k_t, kappa_t = float(tuned["nn.K"]), float(tuned["nn.kappa"])  # type: ignore[arg-type]
    tasks = [t for t in TASKS if _find(rows, "sweep", t, NN_OFF.name) is not None]
    tuned_rows = [(t, _find(rows, "sweep", t, NN_TUNED.name)) for t in tasks]
    size_max = max((abs(_v(r, "change_late_rms_pct")[0]) for _, r in tuned_rows if r is not None), default=math.nan)
    w_max = max((_v(r, "weight_norm_end")[0] for _, r in tuned_rows if r is not None), default=math.nan)
    periods_ms = [1e3 / TASKS[t].frequency for t in tasks]
    lines.append(
        f"1. **Tuned gains: the NN {'does nothing' if size_max < 0.5 else 'changes the error'}**, at most "
        f"{size_max:.2g} % of the late RMS error: "
        + "; ".join(f"{t} {_pct(r)}" for t, r in tuned_rows if r is not None)
        + f" (rows sweep / <task> / paper / `{NN_TUNED.name}`). Why: K = {k_t:g} and kappa = {kappa_t:g} make the "
        f"weights forget with the time constant 1/(K kappa) = {1e3 / (k_t * kappa_t):.2g} ms, shorter than one period "
        f"of any task ({min(periods_ms):.3g}-{max(periods_ms):.3g} ms): what a period teaches is gone by the next "
        f"(||W|| at the end <= {w_max:.2g}). The tuner's cost (20-50 ms runs, docs/tuning.md) never rewarded "
        "memory. A change outside its interval on any task would have said otherwise.")
    parts = []
    for t in tasks:
        base = _find(rows, "sweep", t, NN_BASE.name)
        best = _best_sweep(rows, t)
        rb = _find(rows, "sweep", t, best) if best else None
        off = _find(rows, "sweep", t, NN_OFF.name)
        p90 = base["periods_to_90pct"] if base is not None else None
        parts.append(f"{t}: base {_word(base)} ({_pct(base)}"
                     + (f", 90 % of it by period {p90}" if p90 is not None else "") + f"); best `{best}` "
                     f"{_word(rb)} ({_pct(rb)}: {_late(off):.3g} -> {_late(rb):.3g} nm)")
    lines.append(
        f"2. **A NN that remembers** (base: K = {BASE_NN['nn.K']:g}, kappa = {BASE_NN['nn.kappa']:g}, leak time "
        "1 s; best = lowest late RMS of the one-at-a-time sweep): " + "; ".join(parts)
        + f" (rows sweep / <task> / paper / <config>; {size.seeds} seeds, paired with RISE alone). How fast: "
        "periods to 90 % of the final change at K = 1e6 / 1e9: "
        + "; ".join(f"{t} {_p90(_find(rows, 'sweep', t, 'K=1e+06'))} / {_p90(_find(rows, 'sweep', t, 'K=1e+09'))}"
                    for t in tasks if _find(rows, "sweep", t, "K=1e+06") is not None) + ".")
    for t in tasks:
        sweep = [r for r in rows if r["part"] == "sweep" and r["task"] == t
                 and r["config"] not in (NN_OFF.name, NN_TUNED.name)]
        hurts = [r for r in sweep if _word(r) == "hurts"]
        if sweep and len(hurts) * 2 > len(sweep):
            worst = max(hurts, key=lambda r: _v(r, "change_late_rms_pct")[0])
            helps = [r for r in sweep if _word(r) == "helps"]
            lines.append(
                f"3. **Where it hurts: {t}.** {len(hurts)} of the {len(sweep)} learning configurations make the late "
                f"RMS error worse, up to `{worst['config']}` {_pct(worst)}"
                + (f"; only {_join_configs(helps)} help"
                   if helps else "")
                + f" (rows sweep / {t} / paper / <config>). A hypothesis these runs do not test: the update "
                "W' = K sigma e2 has no correction for the loop's phase at the task's harmonics, which a "
                "repetitive controller needs to make every period better than the last.")
    comp, winners = [], []
    for t in tasks:
        off = _find(rows, "friction", t, NN_OFF.name)
        inv = _find(rows, "friction", t, "rise+ff inverse")
        pd = _find(rows, "friction", t, "pd")
        pdinv = _find(rows, "friction", t, "pd+ff inverse")
        best = _best_sweep(rows, t)
        rb = _find(rows, "sweep", t, best) if best else None
        o, i, b = _late(off), _late(inv), _late(rb)
        if o - i < 0.01 * o:
            note = "the ideal feedforward does not help RISE"
        elif b <= i:
            note = "the NN does at least as well as the ideal feedforward"
        else:
            note = f"the NN gets {100 * (o - b) / (o - i):.0f} % of the ideal's gain" if o > b else \
                "the NN gets none of the ideal's gain"
        comp.append(f"{t}: RISE {o:.3g}, best NN {b:.3g}, RISE + inverse FF {i:.3g} ({note}); tuned PD "
                    f"{_late(pd):.3g}, PD + inverse FF {_late(pdinv):.3g}")
        candidates = {"RISE alone": o, f"RISE + NN `{best}`": b, "RISE + inverse FF": i, "tuned PD": _late(pd),
                      "PD + inverse FF": _late(pdinv)}
        name = min(candidates, key=lambda c: candidates[c] if not math.isnan(candidates[c]) else math.inf)
        winners.append(f"{t} {name}")
    lines.append("4. **Best case against the ideal feedforward and the tuned PD** (late RMS [nm], paper friction): "
                 + "; ".join(comp) + " (rows friction / <task> / paper / <config> and sweep / <task> / paper / "
                 "<best>). Lowest late error per task: " + "; ".join(winners) + ".")
    stat = [(t, _find(rows, "friction", t, "rise+ff static"), _find(rows, "friction", t, NN_OFF.name)) for t in tasks]
    lines.append(
        "5. **The steady-state friction feedforward (the issue's 'ideal model-based' one) is no upper bound**: RISE "
        "+ F_ss(qd') against RISE alone, " + "; ".join(f"{t} {_late(st):.3g} vs {_late(o):.3g} nm" for t, st, o in stat)
        + " (rows friction / <task> / paper / `rise+ff static`). At each reversal F_ss jumps by 2 fs while the true "
        "friction passes through the bristles' presliding spring; the dynamic LuGre feedforward (`rise+ff "
        "dynamic`) and the inverse dynamics (`rise+ff inverse`) are the bounds used above.")
    ch = []
    for t in tasks:
        paper_off = _late(_find(rows, "friction", t, NN_OFF.name))
        for fr in FRICTIONS:
            if fr == "paper":
                continue
            off = _find(rows, "friction", t, NN_OFF.name, fr)
            nn = _find(rows, "friction", t, NN_BASE.name, fr)
            dyn = _find(rows, "friction", t, "rise+ff dynamic", fr)
            if off is None or _late(off) < 1.1 * paper_off:
                continue
            o, n, d = _late(off), _late(nn), _late(dyn)
            if o - d < 0.05 * o:
                note = ""
            elif n >= o:
                note = ": the NN recovers nothing of it"
            else:
                note = f": the NN recovers {100 * (o - n) / (o - d):.0f} % of what the ideal friction feedforward does"
            ch.append(f"{t} / {fr}: RISE {paper_off:.3g} -> {o:.3g} nm; base NN {n:.3g} ({_pct(nn)}), dynamic FF "
                      f"{d:.3g}" + note)
    lines.append("6. **Changed friction, where it raises RISE's error by more than 10 %:** " + "; ".join(ch)
                 + " (rows friction / <task> / <friction> / <config>). Elsewhere RISE alone absorbs the change "
                 "(part 2's table).")
    stab = []
    for t in TASKS:
        for kappa in STABILITY_KAPPA:
            found = [(k, _find(rows, "stability", t, f"K={k:g} kappa={kappa:g}")) for k in STABILITY_K]
            found = [(k, r) for k, r in found if r is not None]
            if not found:
                continue
            unstable = [(k, r) for k, r in found if r["unstable"] or r["diverged"]]
            stable = [(k, r) for k, r in found if not (r["unstable"] or r["diverged"])]
            settled = [f"{k:g}" for k, r in stable if _v(r, "weight_growth_second_half")[0] <= 1.1]
            growing = [f"{k:g} (x{_v(r, 'weight_growth_second_half')[0]:.2g})" for k, r in stable
                       if _v(r, "weight_growth_second_half")[0] > 1.1]
            text = (f"{t}, kappa = {kappa:g}: ||W|| settles (end / mid-run <= 1.1) at K = "
                    f"{', '.join(settled) or 'none'}; still grows at K = {', '.join(growing) or 'none'}; ")
            if unstable:
                k, r = unstable[0]
                text += (f"unstable from K = {k:g} ({r['unstable']} of {r['seeds']} seeds, late error "
                         f"x{_v(r, 'late_rms_ratio')[0]:.2g} of RISE alone's, ||W|| {_v(r, 'weight_norm_end')[0]:.2g})")
            else:
                text += f"stable up to K = {found[-1][0]:g}"
            stab.append(text)
    fh = []
    for t in tasks:
        base = _find(rows, "sweep", t, NN_BASE.name)
        g = _v(base, "f_hat_growth_second_half")[0]
        fh.append(f"{t} {_v(base, 'late_f_hat_peak_v')[0]:.3g} V ({'settled' if g <= 1.1 else 'growing'}: "
                  f"x{g:.3g} over the second half; u_max {TASKS[t].u_max:g} V, RMS u "
                  f"{_v(base, 'late_u_rms_v')[0]:.2g} V)")
    strong = [(t, _find(rows, "sweep", t, "kappa=1e-06")) for t in tasks]
    strong = [(t, r) for t, r in strong if r is not None]
    lines.append("7. **Stability** (rows stability / <task> / paper / K=.. kappa=..; 'unstable' = late RMS error "
                 f"over {UNSTABLE_FACTOR:g} x RISE alone's with the same seed): " + "; ".join(stab)
                 + ". The sampled law itself refuses Te K kappa >= 1 (a parameter check). "
                 + (("A leak strong enough to bound the weights fast also stops the learning: "
                     if all(_word(r) != "helps" for _, r in strong) else "A strong leak: ")
                    + "kappa = 1e-6 at K = 1e8 (leak time 10 ms) " + "; ".join(f"{t} {_pct(r)}" for t, r in strong)
                    + " (rows sweep / <task> / paper / kappa=1e-06). " if strong else "")
                 + "With every learning NN the command splits into two large opposite terms: peak |F_hat| late "
                 "with the base NN " + "; ".join(fh) + ". F_hat integrates W.sigma (eq. 18) and the RISE integral "
                 "cancels what the command does not need.")
    return lines


def write_report(cells: Sequence[Cell], rows: Sequence[Row], size: StudySize, out_dir: Path, seconds: float,
                 command: str, version: str) -> Path:
    """Write results.json, the figures and report.md into ``out_dir``; returns the report's path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    learning_curve_figure(cells, rows, out_dir / "learning_curves.png")
    weights_figure(cells, out_dir / "weights.png")
    friction_figure(rows, out_dir / "friction.png")
    runs = sum(int(r["seeds"]) for r in rows)
    samples = sum(int(r["seeds"]) * size.periods * TASKS[str(r["task"])].period_samples for r in rows)
    (out_dir / "results.json").write_text(json.dumps(
        {"version": version, "command": command, "seconds": round(seconds, 1), "size": {
            "periods": size.periods, "seeds": size.seeds, "friction_seeds": size.friction_seeds, "late": size.late,
            "tasks": list(size.tasks)}, "runs": runs, "samples": samples, "rows": list(rows)}, indent=1,
        default=float) + "\n")
    pd = tuned_pd()
    lines = [
        "# Does the NN feedforward earn its place? A learning study", "",
        f"Made by `{command}` at project version `{version}`: {runs} runs, {samples / 1e6:.0f} M samples at "
        f"Te = 50 us, in {seconds:.0f} s on this 2-core machine (shared). Numbers: `results.json`.", "",
        "## What was run", "",
        f"Every run is a learning curve: {size.periods} periods of a periodic sine, the RMS and peak of the true "
        "tracking error qd - q in each period (`hdd_tools/hdd_tools/experiments/learning_curves.py`: the batch "
        "engine's loop on the same plant and controller kernels, keeping per-period sums instead of every sample). "
        f"'Late' = the mean over the last {min(size.late, size.periods // 2)} periods, 'early' = periods 2-11. "
        "Means with 95 % Student-t intervals over the noise seeds; a change 'vs RISE alone' is paired by seed "
        "(same noise), so its interval is that of the difference.", "",
        "Tasks (controller references are sines; vs = 1 mm/s is the paper's Stribeck velocity):", "",
        "| task | amplitude | frequency | peak speed | samples per period | u_max |", "|---|---|---|---|---|---|",
        *[f"| {t.name} | {t.amplitude * 1e6:g} um | {t.frequency:g} Hz | {t.peak_speed / VS:.2g} vs | "
          f"{t.period_samples} | {t.u_max:g} V |" for t in TASKS.values() if t.name in size.tasks], "",
        "The paper's sine never leaves presliding (its 4 um stroke is below fs/s0 = 15 um); the three 20 um sines "
        "slide, stop and slide back through the Stribeck dip twice per period, faster from one to the next.", "",
        f"Controllers: the tuned RISE-NN gains (`hdd_tools/config/tuned_rise_nn.yaml`: K = {tuned_rise_nn()['nn.K']:g}, "
        f"kappa = {tuned_rise_nn()['nn.kappa']:g}, width = {tuned_rise_nn()['nn.width']:g}, 3 neurons per axis) "
        f"and the tuned PD (`tuned_pd.yaml`: Kp = {pd['pd.kp']:g}, Kd = {pd['pd.kd']:g}), tuned on the paper's "
        "scenarios, not on these tasks. No PID was tuned for these tasks; the tuned PD stands for the fixed-gain "
        "baseline.", "",
        f"1. **sweep** (paper friction, {size.seeds} seeds): NN off (`rise`), tuned, and a base that learns (K = "
        f"{BASE_NN['nn.K']:g}, kappa = {BASE_NN['nn.kappa']:g}), then one parameter at a time around the base: "
        "nn.K 1e6-1e9, nn.kappa 0-1e-6, nn.width 0.3-1, nn.neurons 2-4. The whole sweep on "
        f"{', '.join(t for t in FULL_SWEEP_TASKS if t in size.tasks)}; stribeck_2vs (2.5 times the samples of "
        "fast_track) with off, tuned and base only.",
        f"2. **friction** ({size.friction_seeds} seeds): "
        + "; ".join(f"`{k}` = {v}" for k, v in FRICTION_TEXT.items())
        + ". Controllers: RISE alone, RISE + base NN, RISE + an ideal friction feedforward (three oracles that know "
        "the true friction, added to the command: `static` = the steady-state LuGre force at qd', the issue's "
        "'ideal model-based feedforward'; `dynamic` = the true LuGre model driven along qd' (presliding "
        "included); `inverse` = dynamic + the true M qd'', the plant's whole inverse dynamics along the reference, "
        "which is what the paper's NN approximates), tuned PD alone and with the inverse feedforward.",
        f"3. **stability** ({size.friction_seeds} seeds, paper friction): nn.K "
        f"{', '.join(f'{k:g}' for k in STABILITY_K)} with kappa = 0 and 1e-8; the weights' norm ||W|| period by "
        "period.", "",
        "## Verdict", "",
        "Each claim names its rows (part / task / friction / config, the tables below) and could have come out the "
        "other way: a change whose 95 % interval contains 0 is called 'does nothing', and would have been.", "",
        *_verdict(rows, size), "",
        "Figures: `learning_curves.png` (per-period RMS error, seed mean and 95 % band), `weights.png` (||W|| per "
        "period over K, with and without kappa), `friction.png` (late RMS per friction and controller).", "",
        "![learning curves](learning_curves.png)", "", "![weights](weights.png)", "", "![friction](friction.png)",
        "", "## Part 1: the NN's parameters (paper friction)", "", *_sweep_table(rows), "",
        "## Part 2: changed friction, ideal feedforwards, PD (late RMS error [nm])", "", *_friction_table(rows), "",
        "Changes against RISE alone (same seeds):", "",
        "| task | friction | config | change of late RMS | change of late peak |", "|---|---|---|---|---|",
        *[f"| {r['task']} | {r['friction']} | {r['config']} | {_pct(r)} | {_pct(r, 'change_late_peak_pct')} |"
          for r in rows if r["part"] == "friction" and r["config"] != NN_OFF.name], "",
        "## Part 3: stability of the weights (paper friction)", "", *_stability_table(rows), "",
    ]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path
