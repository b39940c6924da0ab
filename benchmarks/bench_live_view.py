#!/usr/bin/env python3
"""The loop's lock-step rate with the live view's client subscribed and not, interleaved within one run.

    source bringup_scripts/env.sh && python benchmarks/bench_live_view.py [--samples 150000] [--window 2]
        [--settle 0.7] [--rate 100] [--channels all|plot] [--nice 0 [10 idle]] [--client-idle] [--json FILE]

One recorded PD step run (separate processes, as the bringup runs it) with `ros2 run hdd_tools live_view`
running and a Foxglove client connected all along (hdd_tools.rostools.live_view.ws_client). The run is cut into
windows of `--window` s, grouped in cycles: one window with no client subscription (so the live view holds no ROS
subscription either: it subscribes only while a client watches), and one per `--nice` level with the client
subscribed to the four loop channels and the plot page's channel (`--channels plot`: the plot page's only) and
every thread of the live view at that nice level (an experiment: the live view itself does not change its
priority). Each cycle rotates the order of its windows, so that neither a
drift of the machine's load nor a window's position favours a state. The loop's rate in a window: the measurements
the plant published in it, the first `--settle` s of each window left out (the live view (un)subscribing, DDS (un)matching, a new priority taking effect).

The loop's rate in a window counts the measurements whose source timestamps (set by the plant's writer when it
publishes) fall in it, taken by a reliable reader of this process polled in batches: the recorder's receive times
are no good for this on a loaded machine, a starved recorder receives in bursts (windows of 0 and of 2x).

Why interleaved: this 2-core machine is shared; separate on/off runs one after the other differed by up to 2x
in rate for reasons that had nothing to do with the live view. Windows of a few seconds, alternated over one run,
see the same load. Printed per state: the median rate, its ratio to the off windows' median, and the per-cycle
ratios on/off (median, quartiles, range, how many below 0.90). Target: on/off >= 0.90 (at most 10 % lower).
Renicing the live view's threads to a lower nice value than it has needs root (CAP_SYS_NICE).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from hdd_common.display import DISPLAY_RATE
from hdd_common.topics import MEASUREMENT
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.graph_runner import GraphRun, RunFailed
from hdd_tools.rostools.live_view.channels import LOOP_TYPES, PLOT_TOPIC
from hdd_tools.rostools.live_view.launch import start_live_view
from hdd_tools.rostools.live_view.ws_client import FoxgloveClient
from hdd_tools.rostools.ros_domain import ensure_own_domain

TARGET = 0.90
OFF = "off"


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s] (/proc/<pid>/stat)."""
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


IDLE = "idle"  # SCHED_IDLE instead of a nice level: a waking thread never preempts a normal one


def priority(text: str) -> int | str:
    if text == IDLE:
        return IDLE
    value = int(text)
    if not 0 <= value <= 19:
        raise argparse.ArgumentTypeError(f"must be 0-19 or {IDLE}, got {text}")
    return value


def renice(pid: int, level: int | str) -> None:
    """Every thread of a process to this nice level, or to SCHED_IDLE (Linux's are per thread)."""
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            if level == IDLE:
                os.sched_setscheduler(int(tid), os.SCHED_IDLE, os.sched_param(0))
            else:
                os.sched_setscheduler(int(tid), os.SCHED_OTHER, os.sched_param(0))
                os.setpriority(os.PRIO_PROCESS, int(tid), level)
        except ProcessLookupError:  # a thread that just ended
            pass


def on_state(level: int | str) -> str:
    return f"on, {level}" if level == IDLE else f"on, nice {level}"


class PublishTimes:
    """Source timestamps [ns, wall clock] of every /hdd/measurement, from a reliable reader that no executor spins:
    a thread takes what arrived in batches (no Python callback per message)."""

    POLL_S = 0.1

    def __init__(self) -> None:
        import rclpy
        from hdd_interfaces.msg import Measurement
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("bench_live_view_clock", context=self.context)
        self.sub = self.node.create_subscription(Measurement, MEASUREMENT, lambda _m: None, QoSProfile(
            depth=100000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        self.times: list[int] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _take(self) -> None:
        with self.sub.handle:
            while (taken := self.sub.handle.take_message(self.sub.msg_type, True)) is not None:
                self.times.append(taken[1]["source_timestamp"])

    def _run(self) -> None:
        while not self.stop.wait(self.POLL_S):
            self._take()

    def close(self) -> np.ndarray:
        self.stop.set()
        self.thread.join()
        self._take()
        self.node.destroy_node()
        self.context.try_shutdown()
        return np.sort(np.asarray(self.times, dtype=np.int64))


class Pump:
    """Reads the client's frames in a thread (the live view must never block on a slow client)."""

    def __init__(self, client: FoxgloveClient, idle: bool = False) -> None:
        self.client, self.received, self.stop, self.idle = client, 0, threading.Event(), idle
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        if self.idle:  # this thread only (Linux): the client then never takes the CPU from the loop
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        while not self.stop.is_set():
            self.client.pump(0.1)
            if self.client.messages:
                self.received += len(self.client.messages)
                self.client.messages.clear()

    def close(self) -> None:
        self.stop.set()
        self.thread.join()


def cycle_order(cycle: int, states: list[str]) -> list[str]:
    """The states of one cycle, rotated by the cycle's index."""
    k = cycle % len(states)
    return states[k:] + states[:k]


def loop_cpu_seconds(graph: GraphRun) -> float:
    """CPU time so far of the loop's processes (plant, controller, recorder) [s]."""
    total = 0.0
    for proc in list(graph.processes):
        try:
            total += cpu_seconds(proc.popen.pid)
        except OSError:  # ended
            pass
    return total


def run_windows(run: threading.Thread, graph: GraphRun, client: FoxgloveClient, pump: Pump, live_pid: int,
                topics: list[str], levels: list[int | str], window: float, settle: float) -> list[dict]:
    """Windows in rotated cycles until the run ends; each window's state, times and counts."""
    plant_log = graph.run_dir / "logs" / "plant.log"
    while run.is_alive() and not (plant_log.exists() and "starting" in plant_log.read_text(errors="replace")):
        time.sleep(0.05)
    states = [OFF, *map(on_state, levels)]
    found: list[dict] = []
    ids: list[int] = []
    cycle = 0
    while run.is_alive():
        for state in cycle_order(cycle, states):
            if state == OFF:
                if ids:
                    client.unsubscribe(ids)
                    ids = []
            else:
                renice(live_pid, levels[states.index(state) - 1])
                if not ids:
                    ids = client.subscribe(topics)
            w = {"state": state, "cycle": cycle, "t0": time.time_ns(), "cpu0": cpu_seconds(live_pid),
                 "rx0": pump.received}
            t_start = time.monotonic()
            while run.is_alive() and time.monotonic() < t_start + settle:
                time.sleep(0.01)
            w.update(ts=time.time_ns(), loop_cpu0=loop_cpu_seconds(graph))
            while run.is_alive() and time.monotonic() < t_start + window:
                time.sleep(0.05)
            if not run.is_alive():
                return found  # the run ended inside this window: left out
            w.update(t1=time.time_ns(), cpu1=cpu_seconds(live_pid), rx1=pump.received,
                     loop_cpu1=loop_cpu_seconds(graph))
            found.append(w)
        cycle += 1
    return found


def add_rates(published: np.ndarray, windows: list[dict]) -> list[dict]:
    """Each window's loop rate (measurements published in it after its settling time) and the loop processes' CPU
    time per sample then. Windows past the plant's last sample (the run ending) are dropped, and so are the cycles
    they break."""
    for w in windows:
        n = int(np.searchsorted(published, w["t1"]) - np.searchsorted(published, w["ts"]))
        w["rate"] = n / ((w["t1"] - w["ts"]) / 1e9)
        w["loop_cpu_us_per_sample"] = 1e6 * (w["loop_cpu1"] - w["loop_cpu0"]) / n if n else float("nan")
        seconds = (w["t1"] - w["t0"]) / 1e9
        w["cpu"] = (w["cpu1"] - w["cpu0"]) / seconds
        w["client_rx_per_s"] = (w["rx1"] - w["rx0"]) / seconds
    broken = {w["cycle"] for w in windows if w["t1"] > published[-1]}
    return [w for w in windows if w["cycle"] not in broken]


def summary(windows: list[dict], states: list[str]) -> dict:
    by_cycle: dict[int, dict[str, float]] = {}
    for w in windows:
        by_cycle.setdefault(w["cycle"], {})[w["state"]] = w["rate"]
    complete = [c for c in by_cycle.values() if len(c) == len(states)]
    off_windows = [w for w in windows if w["state"] == OFF]
    off = statistics.median(w["rate"] for w in off_windows)
    result: dict = {"cycles": len(complete), "median_off": off,
                    "live_view_cpu_off": statistics.median(w["cpu"] for w in off_windows),
                    "loop_cpu_us_per_sample_off": float(np.nanmedian([w["loop_cpu_us_per_sample"] for w in off_windows]))}
    rng = np.random.default_rng(16)
    for state in states[1:]:
        ratios = [c[state] / c[OFF] for c in complete if c[OFF] > 0]
        q1, q2, q3 = np.percentile(ratios, [25, 50, 75])
        # 95 % interval of the median ratio: the cycles resampled with replacement (bootstrap)
        boot = np.median(rng.choice(ratios, size=(4000, len(ratios))), axis=1)
        mine = [w for w in windows if w["state"] == state]
        result[state] = {
            "median": statistics.median(w["rate"] for w in mine),
            "ratio_of_medians": statistics.median(w["rate"] for w in mine) / off,
            "cycle_ratio_median": float(q2), "cycle_ratio_q1": float(q1), "cycle_ratio_q3": float(q3),
            "cycle_ratio_ci95": [float(x) for x in np.percentile(boot, [2.5, 97.5])],
            "cycle_ratio_min": min(ratios), "cycle_ratio_max": max(ratios),
            "loop_cpu_us_per_sample": float(np.nanmedian([w["loop_cpu_us_per_sample"] for w in mine])),
            "cycles_below_target": sum(r < TARGET for r in ratios), "cycle_ratios": ratios,
            "live_view_cpu": statistics.median(w["cpu"] for w in mine),
            "client_rx_per_s": statistics.median(w["client_rx_per_s"] for w in mine)}
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=150000, help="length of the one run (%(default)s)")
    parser.add_argument("--window", type=float, default=2.0, help="seconds per window (%(default)s)")
    parser.add_argument("--settle", type=float, default=0.7, help="seconds left out at each window's start")
    parser.add_argument("--rate", type=float, default=DISPLAY_RATE.default,
                        help="the loop nodes' display_rate [Hz] (%(default)s): how often they mirror a sample")
    parser.add_argument("--channels", choices=("all", "plot"), default="all",
                        help="what the client subscribes to: every channel, or the plot page's only (%(default)s)")
    parser.add_argument("--nice", type=priority, nargs="+", default=[0], metavar="N",
                        help="nice level(s) 0-19 of the live view's threads in the subscribed windows, or idle "
                        "(SCHED_IDLE); several: one subscribed window per level in each cycle (%(default)s)")
    parser.add_argument("--client-idle", action="store_true",
                        help="run this process's client thread as SCHED_IDLE: the live view's own cost, without "
                        "that of a client on the same machine")
    parser.add_argument("--json", type=Path, help="also write the windows and the summary to this file")
    args = parser.parse_args()
    if not 0 <= args.settle < args.window:
        parser.error("--settle must be >= 0 and shorter than --window")
    ensure_own_domain()
    cfg = build_run_config("step", "pd", overrides=[f"num_samples:={args.samples}", f"display_rate:={args.rate}"])
    topics = [*LOOP_TYPES, PLOT_TOPIC] if args.channels == "all" else [PLOT_TOPIC]
    states = [OFF, *map(on_state, args.nice)]
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench_live_view_") as tmp:
        live = start_live_view(Path(tmp) / "live_view.log", ["--port", "0", "--http-port", "-1"])
        errors: list[BaseException] = []

        graph = GraphRun(cfg, Path(tmp) / "run", timeout=1800)

        def run() -> None:
            try:
                with graph:
                    graph.run()
            except (RunFailed, OSError) as exc:
                errors.append(exc)

        try:
            with FoxgloveClient(live.ws_url) as client:
                client.wait_for(lambda: all(t in client.channels for t in topics), "advertisement")
                pump = Pump(client, args.client_idle)
                clock = PublishTimes()
                runner = threading.Thread(target=run)
                runner.start()
                try:
                    windows = run_windows(runner, graph, client, pump, live.popen.pid, topics, args.nice,
                                          args.window, args.settle)
                finally:
                    runner.join()
                    pump.close()
                    published = clock.close()
        finally:
            live.stop()
        if errors:
            print(f"the run failed: {errors[0]}")
            return 1
        windows = add_rates(published, windows)
    if len({w["cycle"] for w in windows}) < 3:
        print(f"only {len(windows)} usable windows: give more --samples")
        return 1
    s = summary(windows, states)
    print(f"one recorded PD run of {args.samples} samples, separate processes; client on {args.channels} channels"
          f"{' (SCHED_IDLE)' if args.client_idle else ''}, "
          f"display rate {args.rate:g} Hz; {len(windows)} windows of {args.window:g} s (first {args.settle:g} s "
          f"left out) in {s['cycles']} cycles of {', '.join(states)}; load average {load0:.1f} -> "
          f"{os.getloadavg()[0]:.1f}, {os.cpu_count()} CPUs")
    print("| window | cycle | state | loop rate [samples/s] | loop CPU [us/sample] | live view CPU [% of a core] | "
          "client messages/s |\n|---|---|---|---|---|---|---|")
    for i, w in enumerate(windows, start=1):
        print(f"| {i} | {w['cycle'] + 1} | {w['state']} | {w['rate']:.0f} | {w['loop_cpu_us_per_sample']:.0f} | "
              f"{100 * w['cpu']:.0f} | {w['client_rx_per_s']:.0f} |")
    print(f"\nwindows off: median {s['median_off']:.0f} samples/s, loop CPU {s['loop_cpu_us_per_sample_off']:.0f} "
          f"us/sample, live view CPU {100 * s['live_view_cpu_off']:.0f} % of a core")
    for state in states[1:]:
        r = s[state]
        print(f"{state}: median {r['median']:.0f} samples/s, on/off {r['ratio_of_medians']:.3f} (medians); per cycle "
              f"median {r['cycle_ratio_median']:.3f} (95 % interval {r['cycle_ratio_ci95'][0]:.3f}-"
              f"{r['cycle_ratio_ci95'][1]:.3f}), quartiles {r['cycle_ratio_q1']:.3f}-{r['cycle_ratio_q3']:.3f}, "
              f"range {r['cycle_ratio_min']:.3f}-{r['cycle_ratio_max']:.3f}, {r['cycles_below_target']}/"
              f"{s['cycles']} below {TARGET:.2f}; loop CPU {r['loop_cpu_us_per_sample']:.0f} us/sample; live view CPU {100 * r['live_view_cpu']:.0f} % of a core, client "
              f"{r['client_rx_per_s']:.0f} messages/s")
    if args.json:
        args.json.write_text(json.dumps({"args": {**vars(args), "json": str(args.json)}, "summary": s,
                                         "windows": windows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
