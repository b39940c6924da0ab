"""Seek study (docs/seek.md): seek time against length (1-1000 tracks) on the paper's LuGre VCM plant and on the
HDD benchmark plant's nominal variation for each follower, the benchmark's own seek test (example2: 1 and 10
tracks over its plant variations), and a random-seek workload.

`python -m hdd_tools.experiments.seek_study [docs_dir]` (default docs) writes ``results/seek_study.md`` (every
table, the workload's per-seek rows too) and ``figures/seek_time_vs_length.png``, ``figures/seek_one.png``.

Every run is the nodes' loop (measure, control, advance) on the plant's and the servo's public APIs, the objects the
node graph steps: the node's law holds track 0, then each request starts a SeekServo from the running law's state
(as the action server does), which seeks, settles and follows the target for the request's service time. The
samples are recorded as the bag records them (ControllerState's controller_type, qd, y, u) and scored by
evaluation.seek_metrics.run_seeks, the scorer's function. The benchmark baseline (two commands per sample) is
stepped in process (seek_baseline.BaselineFollower) and drives the plant's advance_commands.
"""
from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from hdd_controller_pkg import parameters
from hdd_controller_pkg.seek_servo import SeekServo, make_follower
from hdd_plant_pkg.benchmark import SAMPLE_TIME as BENCHMARK_TE
from hdd_plant_pkg.benchmark import TRACK_PITCH as BENCHMARK_PITCH
from hdd_plant_pkg.benchmark import num_variations
from hdd_plant_pkg.benchmark.model import plant_set
from hdd_plant_pkg.factory import make_plant

from hdd_tools.experiments.benchmark_study import DISTURBANCES, GAINS, controller_values
from hdd_tools.experiments.benchmark_study import plant_values as benchmark_plant_values
from hdd_tools.analysis.seek_metrics import SeekMetrics, run_seeks, seeks_markdown

LENGTHS = (1, 10, 100, 1000)
FOLLOWERS = ("rise_nn", "pid", "pd")
START = 20  # samples of holding track 0 before the first request
HOLD = 5e-3  # s of track following after each single seek settles (its residual vibration)
# The benchmark's seek test (example2/00Readme.txt): 1 and 10 tracks, seek time to +-0.1 track, every plant of
# parameter set 2 (18 mechanical models x 3 loop gains, the set example2 loads), the seek model (rigid body 1/s^2,
# SetPlantModel.m), no disturbance (the demo's), residual vibration over the 10 ms after the seek.
BENCHMARK_SET = 2
BENCHMARK_LENGTHS = (1, 10)
BENCHMARK_NOMINAL = 0  # variation 0: the nominal mechanical model at the nominal loop gain (model.variation)
BENCHMARK_FOLLOWERS = ("pd", "rise_nn", "benchmark_baseline")
BENCHMARK_HOLD = 10e-3
BENCHMARK_INPUT_LIMIT = 0.02  # A: the test sets none; 20 mA accelerates a 10-track seek in about the demo's time
BENCHMARK_VELOCITY_CUTOFF_HZ = float(GAINS["pd"]["derivative_cutoff_hz"])
"""The seek's velocity filter for a follower without one of its own (the baseline): PD's tuned cutoff. Unfiltered
(the default 0 Hz) the estimate's noise and the input delay made the PTOS overshoot 1000 tracks by 3.1 tracks."""


def benchmark_seek_settings(parameter_set: int = BENCHMARK_SET, longest: int = LENGTHS[-1]) -> dict[str, object]:
    """The PTOS for the benchmark plant, derived from it in this one place: b = Kg of the set (the seek model's
    rigid-body gain 1/s^2, m/(s^2 A)), u_max = BENCHMARK_INPUT_LIMIT, the velocity limit = the speed of the
    discounted profile sqrt(2 alpha b u_max |e|) at the longest seek (so it never binds in the study: every seek
    is time-optimal up to the discount), the pitch and sample time of the plant. Chosen by hand on 5 of the plants
    and kept in tracks: y_l 4 tracks, alpha 0.5, a 0.3-track window (alpha 0.8 and y_l 2 tracks overshot 1.4
    tracks with the input delay; a 1-track window left 1-track seeks to the PD alone, 4.4 ms; 0.3 tracks: 3.4 ms,
    overshoot <= 0.3 track), a dwell of 20 samples, a 50 ms timeout."""
    b, u_max, alpha = plant_set(parameter_set).input_gain, BENCHMARK_INPUT_LIMIT, 0.5
    return {"u_max": u_max, "seek.acceleration_gain": b, "seek.discount_factor": alpha,
            "seek.switching_distance": 4 * BENCHMARK_PITCH,
            "seek.velocity_limit": math.sqrt(2 * alpha * b * u_max * longest * BENCHMARK_PITCH),
            "seek.settle_window": 0.3 * BENCHMARK_PITCH, "seek.settle_dwell": 20 * BENCHMARK_TE,
            "seek.track_pitch": BENCHMARK_PITCH, "seek.timeout": 0.05}


BENCHMARK_SEEK = benchmark_seek_settings()
WORKLOAD_REQUESTS = 100
WORKLOAD_SPAN = 1000  # requests go to a track drawn uniformly in +-WORKLOAD_SPAN
WORKLOAD_SERVICE = (1e-3, 5e-3)  # s of track following per request (reading or writing), uniform


@dataclass
class Trace:
    """One run's samples as the bag has them (controller_type, qd, y, u), plus the servo's velocity estimate."""

    sample_time: float
    y: np.ndarray
    u: np.ndarray
    mode: np.ndarray
    qd: np.ndarray
    velocity: np.ndarray


def serve(plant, values: Mapping[str, object], requests: Sequence[tuple[float, float]]) -> Trace:
    """Hold track 0, then for each (target [m], service time [s]): seek, settle, follow for the service time."""
    te = float(values["sample_time"])
    law = make_follower({**values, "reference.type": "step", "reference.target": 0.0})
    rows: list[tuple[float, float, str, float, float]] = []

    def step(k: int, controller) -> None:  # a SeekServo, a SampledController, a BaselineFollower
        y = plant.measure(k)
        controller.update(k, y)
        out = controller.last_output
        velocity = controller.velocity if isinstance(controller, SeekServo) else 0.0
        rows.append((y, out.u, out.controller_type, out.qd, velocity))
        commands = getattr(controller, "commands", None)  # the baseline's one command per plant input
        if commands:
            plant.advance_commands(commands)
        else:
            plant.advance(out.u)

    k = 0
    for k in range(START):
        step(k, law)
    state, last = law.state, law.last_output
    for target, service in requests:
        servo = SeekServo(values, target, state, last)
        while not (servo.settled or servo.timed_out):
            k += 1
            step(k, servo)
        for _ in range(round(service / te)):
            k += 1
            step(k, servo)
        state, last = servo.state, servo.last_output
    y, u, mode, qd, v = zip(*rows)
    return Trace(te, np.array(y), np.array(u), np.array(mode), np.array(qd), np.array(v))


def samples_needed(values: Mapping[str, object], requests: Sequence[tuple[float, float]]) -> int:
    """An upper bound of the samples serve() runs (the plant sizes its noise for the run length)."""
    te, timeout = float(values["sample_time"]), float(values["seek.timeout"])
    return START + sum(round(timeout / te) + round(service / te) + 2 for _, service in requests)


def scored(trace: Trace, values: Mapping[str, object]) -> list[SeekMetrics]:
    """The trace's seeks, scored as the scorer scores a bag (the first starts at sample START)."""
    pitch, dwell = float(values["seek.track_pitch"]), float(values["seek.settle_dwell"])
    return run_seeks(trace.sample_time, trace.y, trace.u, trace.mode, trace.qd, pitch,
                     max(1, round(dwell / trace.sample_time)), seeks_known=True)


def lugre_values(law: str) -> dict[str, object]:
    return {**parameters.defaults(), "controller_type": law}


def lugre_seek(tracks: int, law: str) -> tuple[SeekMetrics, Trace]:
    values = lugre_values(law)
    pitch = float(values["seek.track_pitch"])
    requests = [(tracks * pitch, HOLD)]
    trace = serve(make_plant({"num_samples": samples_needed(values, requests)}), values, requests)
    return scored(trace, values)[0], trace


def benchmark_values(law: str) -> dict[str, object]:
    return {**parameters.defaults(), "derivative_cutoff_hz": BENCHMARK_VELOCITY_CUTOFF_HZ, **controller_values(law),
            **BENCHMARK_SEEK}


def benchmark_seek(tracks: int, law: str, variation: int) -> SeekMetrics:
    values = benchmark_values(law)
    requests = [(tracks * BENCHMARK_PITCH, BENCHMARK_HOLD)]
    plant_values = benchmark_plant_values("all", variation, BENCHMARK_SET, 1, samples_needed(values, requests))
    plant_values.update({f"benchmark.{name}.enabled": False for name in DISTURBANCES})
    plant_values["benchmark.seek_mode"] = True
    return scored(serve(make_plant(plant_values), values, requests), values)[0]


def workload(law: str = "rise_nn", seed: int = 1) -> list[SeekMetrics]:
    """WORKLOAD_REQUESTS random requests (a new track each time) served back to back on the LuGre plant."""
    rng = np.random.default_rng(seed)
    values = lugre_values(law)
    pitch = float(values["seek.track_pitch"])
    tracks, previous = [], 0
    while len(tracks) < WORKLOAD_REQUESTS:
        track = int(rng.integers(-WORKLOAD_SPAN, WORKLOAD_SPAN + 1))
        if track != previous:
            tracks.append(track)
            previous = track
    requests = [(t * pitch, float(rng.uniform(*WORKLOAD_SERVICE))) for t in tracks]
    return scored(serve(make_plant({"num_samples": samples_needed(values, requests)}), values, requests), values)


def _summary(rows: list[SeekMetrics]) -> dict[str, float]:
    ok = [r for r in rows if r.settled]
    times = np.array([r.seek_time for r in ok]) * 1e3
    return {"runs": len(rows), "settled": len(ok), "mean": float(np.mean(times)) if ok else math.nan,
            "worst": float(np.max(times)) if ok else math.nan,
            "overshoot": max((r.overshoot_tracks for r in rows), default=math.nan),
            "peak": max((r.peak_command for r in rows), default=math.nan),
            "residual": max((r.residual_3sigma_tracks for r in ok), default=math.nan)}


def main(argv: list[str]) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m hdd_tools.experiments.seek_study",
                                     description="Seek study: writes DOCS/results/seek_study.md and DOCS/figures/"
                                     "seek_time_vs_length.png, seek_one.png (docs/seek.md)")
    parser.add_argument("docs", nargs="?", default="docs", help="documentation directory (default: %(default)s)")
    docs = Path(parser.parse_args(argv).docs)
    try:
        (docs / "figures").mkdir(parents=True, exist_ok=True)
        (docs / "results").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"seek_study: error: cannot write to {docs}: {exc.strerror}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    out = ["# Seek study", "", "Written by `python -m hdd_tools.experiments.seek_study docs` (docs/seek.md).", ""]
    out += ["## LuGre VCM plant: seek time against length", ""]
    lugre: dict[str, list[SeekMetrics]] = {}
    rows = []
    for law in FOLLOWERS:
        for tracks in LENGTHS:
            m, _ = lugre_seek(tracks, law)
            lugre.setdefault(law, []).append(m)
            rows.append({"follower": law, **m.as_dict()})
    out.append(seeks_markdown(rows, ("follower",)))
    out += [f"## HDD benchmark plant: seek time against length (parameter set {BENCHMARK_SET}, nominal plant = "
            f"variation {BENCHMARK_NOMINAL}, seek model, no disturbance)", "",
            f"Commands in mA (the plant's input is a current; the seek saturates at u_max = "
            f"{BENCHMARK_INPUT_LIMIT * 1e3:g} mA, the baseline has no saturation, as the benchmark's loop). PTOS: "
            "seek_study.benchmark_seek_settings, derived from the plant (docs/seek.md).", ""]
    nominal: dict[str, list[SeekMetrics]] = {}
    rows = []
    for law in BENCHMARK_FOLLOWERS:
        for tracks in LENGTHS:
            m = benchmark_seek(tracks, law, BENCHMARK_NOMINAL)
            nominal.setdefault(law, []).append(m)
            rows.append({"follower": law, **m.as_dict(), "peak_command": m.peak_command * 1e3,
                         "rms_command": m.rms_command * 1e3})
    out.append(seeks_markdown(rows, ("follower",)).replace("u [V]", "u [mA]"))
    out += [f"## HDD benchmark seek test (example2): parameter set {BENCHMARK_SET}, "
            f"{num_variations(BENCHMARK_SET)} plants, seek model, no disturbance", "",
            "Seek time to +-0.1 track (the benchmark's criterion, = the write band); mean and worst over the "
            "plants; overshoot, peak command and residual 3 sigma (10 ms after the seek): worst.", "",
            "| follower | tracks | settled | seek time mean [ms] | worst [ms] | overshoot worst [tracks] | "
            "peak u [A] | residual 3 sigma worst [tracks] |", "|---|---|---|---|---|---|---|---|"]
    bench: dict[tuple[str, int], dict[str, float]] = {}
    for law in BENCHMARK_FOLLOWERS:
        for tracks in BENCHMARK_LENGTHS:
            s = _summary([benchmark_seek(tracks, law, v) for v in range(num_variations(BENCHMARK_SET))])
            bench[(law, tracks)] = s
            out.append(f"| {law} | {tracks} | {s['settled']}/{s['runs']} | {s['mean']:.3f} | {s['worst']:.3f} | "
                       f"{s['overshoot']:.3f} | {s['peak']:.3g} | {s['residual']:.4f} |")
    jobs = workload()
    w = _summary(jobs)
    out += ["", f"## Random-seek workload: {WORKLOAD_REQUESTS} requests, LuGre plant, RISE-NN follower", "",
            f"Each request: a track uniform in +-{WORKLOAD_SPAN} (never the current one), then "
            f"{WORKLOAD_SERVICE[0] * 1e3:g}-{WORKLOAD_SERVICE[1] * 1e3:g} ms of track following (seed 1). "
            f"Settled {w['settled']}/{w['runs']}; seek time mean {w['mean']:.2f} ms, worst {w['worst']:.2f} ms; "
            f"overshoot worst {w['overshoot']:.3f} tracks; residual 3 sigma worst {w['residual']:.4f} tracks.", "",
            seeks_markdown([{"request": i + 1, **m.as_dict()} for i, m in enumerate(jobs)], ("request",))]
    _figures(docs / "figures", lugre, nominal, bench, jobs)
    wall = time.perf_counter() - started
    out.append(f"Wall time of this run: {wall:.0f} s.")
    (docs / "results" / "seek_study.md").write_text("\n".join(out) + "\n", encoding="utf-8")
    print("\n".join(out))
    return 0


def _figures(figures: Path, lugre: dict[str, list[SeekMetrics]], nominal: dict[str, list[SeekMetrics]],
             bench: dict[tuple[str, int], dict[str, float]], jobs: list[SeekMetrics]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10.5, 4.8))
    for law, rows in lugre.items():
        ax.plot([r.length_tracks for r in rows], [r.seek_time * 1e3 if r.settled else np.nan for r in rows], "o-",
                label=f"LuGre VCM, {law} follower")
    ok = [j for j in jobs if j.settled]
    ax.plot([j.length_tracks for j in ok], [j.seek_time * 1e3 for j in ok], ".", color="0.5", ms=4,
            label="LuGre VCM, random workload (rise_nn)")
    for i, law in enumerate(BENCHMARK_FOLLOWERS):
        rows = nominal[law]
        line, = ax.plot([r.length_tracks for r in rows], [r.seek_time * 1e3 if r.settled else np.nan for r in rows],
                        "s--", mfc="none", label=f"benchmark plant, nominal, {law} follower")
        lengths = [t for t in BENCHMARK_LENGTHS if bench[(law, t)]["settled"]]
        mean = np.array([bench[(law, t)]["mean"] for t in lengths])
        worst = np.array([bench[(law, t)]["worst"] for t in lengths])
        ax.errorbar(np.array(lengths) * (0.9, 1.0, 1.1)[i], mean, yerr=[np.zeros_like(mean), worst - mean], fmt="s",
                    color=line.get_color(), capsize=3, label=f"benchmark plant, {num_variations(BENCHMARK_SET)} "
                    f"plants (mean, bar to worst), {law}")
    ax.set(xscale="log", xlabel="seek length [tracks]", ylabel="seek time to +-10 % of the pitch [ms]",
           title="Seek time against length (unsettled seeks omitted)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    fig.savefig(figures / "seek_time_vs_length.png", dpi=110)
    plt.close(fig)

    m, tr = lugre_seek(100, "rise_nn")
    pitch = float(lugre_values("rise_nn")["seek.track_pitch"])
    ms = (np.arange(tr.y.size) - START) * tr.sample_time * 1e3
    code = np.select([tr.mode == "seek", tr.mode == "settle"], [0, 1], 2)
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 7.5), sharex=True)
    axes[0].plot(ms, tr.y / pitch, label="y")
    axes[0].plot(ms, tr.qd / pitch, "k--", lw=0.8, label="target")
    axes[0].set_ylabel("position [tracks]")
    axes[0].legend(fontsize=8)
    axes[1].plot(ms, tr.velocity * 1e3)
    axes[1].set_ylabel("velocity est. [mm/s]")
    axes[2].step(ms, code, where="post")
    axes[2].set_yticks([0, 1, 2], ["seek", "settle", "follow"])
    axes[2].set_ylabel("mode")
    axes[3].plot(ms, tr.u, lw=0.8)
    axes[3].set_ylabel("command u [V]")
    axes[3].set_xlabel("time after the goal [ms]")
    for a in axes:
        a.grid(True, alpha=0.3)
        a.axvline(m.seek_time * 1e3, color="r", lw=0.6, ls=":")
    axes[0].set_title(f"One 100-track seek, LuGre VCM, RISE-NN follower: seek time {m.seek_time * 1e3:.2f} ms "
                      "(red line)", fontsize=10)
    fig.tight_layout()
    fig.savefig(figures / "seek_one.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
