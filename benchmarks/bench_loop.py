#!/usr/bin/env python3
"""Benchmark suite of the loop on this machine, in one run: limits, our figures, ratios. Not a test.

    source bringup_scripts/env.sh && python benchmarks/bench_loop.py [--quick] [--samples 8000] [--json PATH]

Measures (each once, one after the other, never two at once):
  * bare rclpy ping-pong (std_msgs/Float64 each way, wait for each reply): two processes and one process,
    EventsExecutor, reliable and best effort, message objects; and reliable with serialized bytes (raw=True
    subscriptions, bytes published), which is how our loop nodes move messages: round trips/s, latency p50/p99, CPU;
  * our plant-controller lock-step: two processes (no recorder), three processes (recording), composed in one
    process with and without the recorder, loop topics intra-process (the default) and through DDS
    (hdd_tools.rostools.composed): samples/s, sample period p50/p99 from the bag's receive times (recording runs), CPU;
  * the in-process simulator for one run and the batch simulator for 4096 runs (1 and 2 workers);
  * hdd_tools.bag.read_series on the largest bag of the run vs rosbags' AnyReader deserialising the same bag.
Prints a table (our figure, the limit it is compared with, the ratio) and writes JSON (benchmarks/results.json).
The machine has 2 cores shared with other work: compare ratios within one run, and repeat.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hdd_common.number_format import format_number

HERE = Path(__file__).resolve().parent
PING, PONG = "/bench/ping", "/bench/pong"
LOOP_TOPICS = ("/hdd/measurement", "/hdd/command", "/hdd/plant_state", "/hdd/controller_state", "/clock")


# ----------------------------------------------------------------------------------------- ping-pong
def _qos(reliability: str):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rel = ReliabilityPolicy.RELIABLE if reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
    return QoSProfile(depth=10, reliability=rel)


def _ponger_node(context, reliability: str, raw: bool = False):
    from rclpy.node import Node
    from std_msgs.msg import Float64

    node = Node("bench_ponger", context=context, use_global_arguments=False, start_parameter_services=False)
    pub = node.create_publisher(Float64, PONG, _qos(reliability))
    node.pings = 0
    node.cpu = [None, None]

    def on_ping(msg: Float64 | bytes) -> None:  # bytes with raw=True: published back raw
        if node.pings == 0:
            node.cpu[0] = time.process_time()
        node.pings += 1
        node.cpu[1] = time.process_time()
        pub.publish(msg)

    node.sub = node.create_subscription(Float64, PING, on_ping, _qos(reliability), raw=raw)
    node.pub = pub
    return node


def ponger_main(reliability: str, count: int, raw: bool = False) -> int:
    """Child process of the two-process ping-pong: answer `count` pings (or until SIGTERM), print CPU JSON."""
    import rclpy
    from rclpy.experimental import EventsExecutor

    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    node = _ponger_node(context, reliability, raw)
    ex = EventsExecutor(context=context)
    ex.add_node(node)
    deadline = time.monotonic() + 120
    try:
        while context.ok() and node.pings < count and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.2)
        linger = time.monotonic() + 0.5  # let the last reply reach the pinger before this node goes away
        while context.ok() and time.monotonic() < linger:
            ex.spin_once(timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    finally:
        c0, c1 = node.cpu
        print(json.dumps({"pings": node.pings, "cpu_s": (c1 - c0) if c0 is not None else None}), flush=True)
        ex.shutdown()
        node.destroy_node()
        context.try_shutdown()
    return 0


def ping_pong(layout: str, reliability: str, n: int, warmup: int = 300, raw: bool = False) -> dict:
    """Round trips/s, latency p50/p99 [us] and CPU [% of one core] of the bare ping-pong (``raw``: bytes)."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.task import Future
    from std_msgs.msg import Float64

    child = None
    if layout == "two_process":
        env = dict(os.environ)
        child = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--_ponger", reliability,
                                  str(n + warmup), "raw" if raw else "typed"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env,
                                 text=True, start_new_session=True)
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    node = Node("bench_pinger", context=context, use_global_arguments=False, start_parameter_services=False)
    ex = EventsExecutor(context=context)
    ponger = None
    if layout == "one_process":
        ponger = _ponger_node(context, reliability, raw)
        ex.add_node(ponger)
    pub = node.create_publisher(Float64, PING, _qos(reliability))
    lat = np.zeros(n)
    state = {"i": -warmup, "t_send": 0, "t0": 0.0, "t1": 0.0, "cpu0": 0.0, "cpu1": 0.0, "resent": 0,
             "last": time.monotonic()}
    done = Future()
    msg = Float64()
    if raw:
        from rclpy.serialization import serialize_message

        payload = serialize_message(msg)

    def send() -> None:
        state["t_send"] = time.perf_counter_ns()
        state["last"] = time.monotonic()
        pub.publish(payload if raw else msg)

    def on_pong(_m: Float64) -> None:
        now = time.perf_counter_ns()
        i = state["i"]
        if i >= 0:
            lat[i] = now - state["t_send"]
        elif i == -1:
            state["t0"], state["cpu0"] = time.perf_counter(), time.process_time()
        state["i"] = i = i + 1
        if i >= n:
            state["t1"], state["cpu1"] = time.perf_counter(), time.process_time()
            done.set_result(True)
            return
        if not raw:
            msg.data = float(i)
        send()

    def watchdog() -> None:  # a best-effort message may be lost: send again
        if not done.done() and time.monotonic() - state["last"] > 0.5 and state["t_send"]:
            state["resent"] += 1
            send()

    node.create_subscription(Float64, PONG, on_pong, _qos(reliability), raw=raw)
    node.create_timer(0.1, watchdog)
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1 or node.count_publishers(PONG) < 1:
            if time.monotonic() > deadline:
                raise RuntimeError("ping-pong peers never matched")
            ex.spin_once(timeout_sec=0.01)
        time.sleep(0.2)
        send()
        deadline = time.monotonic() + 120
        while not done.done() and time.monotonic() < deadline:
            ex.spin_until_future_complete(done, timeout_sec=1.0)
        if not done.done():
            raise RuntimeError(f"ping-pong stalled at {state['i']} of {n}")
    finally:
        ex.shutdown()
        node.destroy_node()
        if ponger is not None:
            ponger.destroy_node()
        context.try_shutdown()
    wall = state["t1"] - state["t0"]
    cpu = (state["cpu1"] - state["cpu0"]) / wall * 100.0
    child_cpu = None
    if child is not None:
        out, _ = child.communicate(timeout=30)
        try:
            child_cpu_s = json.loads(out.strip().splitlines()[-1])["cpu_s"]
            child_cpu = child_cpu_s / wall * 100.0 if child_cpu_s is not None else None
        except (ValueError, IndexError, KeyError):
            child_cpu = None
    us = lat / 1e3
    return {"round_trips_per_s": n / wall, "p50_us": float(np.percentile(us, 50)),
            "p99_us": float(np.percentile(us, 99)), "cpu_pct": cpu, "peer_cpu_pct": child_cpu,
            "resent": state["resent"], "n": n}


# ----------------------------------------------------------------------------------------- lock-step
def _bag_latency(bag: Path) -> dict:
    from hdd_tools.bag import open_bag

    b = open_bag(bag)
    meas = np.array(b.raw("/hdd/measurement").publish_times, dtype=np.int64)  # receive times at the recorder
    cmd = np.array(b.raw("/hdd/command").publish_times, dtype=np.int64)
    period = np.diff(meas) / 1e3
    turn = (cmd[: len(meas)] - meas[: len(cmd)]) / 1e3
    return {"period_p50_us": float(np.percentile(period, 50)), "period_p99_us": float(np.percentile(period, 99)),
            "controller_turnaround_p50_us": float(np.percentile(turn, 50))}


def lock_step(layout: str, controller: str, samples: int, record: bool, tmp: Path) -> dict:
    from hdd_tools.rostools.composed import run_composed
    from hdd_tools.rostools.graph_runner import run_graph
    from hdd_tools.engine.run_config import build_run_config

    cfg = build_run_config("step", controller, overrides=[f"num_samples:={samples}"])
    run_dir = tmp / f"{layout}_{controller}_{'rec' if record else 'norec'}"
    c0, t0 = os.times(), time.perf_counter()
    if layout.startswith("composed"):
        result = run_composed(cfg, run_dir, record=record, timeout=600, intra_process=layout == "composed")
    else:
        result = run_graph(cfg, run_dir, record=record, timeout=600)
    wall = time.perf_counter() - t0
    c1 = os.times()
    cpu_s = (c1.user - c0.user + c1.system - c0.system + c1.children_user - c0.children_user
             + c1.children_system - c0.children_system)
    out = {"samples_per_s": result.samples_per_second, "wall_s": wall,
           "round_trip_p50_us": result.round_trip_us[0], "round_trip_p99_us": result.round_trip_us[1],
           "cpu_pct_of_one_core_incl_startup": cpu_s / wall * 100.0, "bag": str(result.bag) if result.bag else None}
    if result.bag:
        out.update(_bag_latency(result.bag))
    return out


# ----------------------------------------------------------------------------------------- simulators
def simulators(samples: int, runs: int, batch_samples: int) -> dict:
    from hdd_tools.engine.batch_simulator import simulate_batch
    from hdd_tools.engine.run_config import build_run_config
    from hdd_tools.engine.simulator import simulate

    out: dict = {}
    for controller in ("pd", "rise_nn"):
        cfg = build_run_config("step", controller, overrides=[f"num_samples:={samples}"])
        t0 = time.perf_counter()
        simulate(*cfg.physics())
        out[f"simulator_{controller}"] = {"samples_per_s": samples / (time.perf_counter() - t0)}
        base = build_run_config("step", controller, overrides=[f"num_samples:={batch_samples}"]).physics()
        batch = [({**base[0], "noise.seed": s}, base[1]) for s in range(runs)]
        for workers in (1, 2):
            t0 = time.perf_counter()
            simulate_batch(batch, workers=workers)
            dt = time.perf_counter() - t0
            out[f"batch_{controller}_workers{workers}"] = {"samples_per_s": runs * batch_samples / dt,
                                                           "runs": runs, "samples": batch_samples, "wall_s": dt}
    return out


def interpreted_simulator(samples: int) -> dict:
    """The in-process simulator with the kernels interpreted (NUMBA_DISABLE_JIT=1), in a child process."""
    code = ("import sys, time; from hdd_tools.engine.run_config import build_run_config; "
            "from hdd_tools.engine.simulator import simulate\n"
            "for c in ('pd', 'rise_nn'):\n"
            f"    cfg = build_run_config('step', c, overrides=['num_samples:={samples}'])\n"
            "    t0 = time.perf_counter(); simulate(*cfg.physics())\n"
            f"    print(c, {samples} / (time.perf_counter() - t0))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=True,
                         env={**os.environ, "NUMBA_DISABLE_JIT": "1"}).stdout
    return {f"simulator_{c}_interpreted": {"samples_per_s": float(r)} for c, r in (ln.split() for ln in
                                                                                  out.splitlines())}


def bag_writer(n: int = 100_000) -> dict:
    """us per message: our BagWriter.write vs mcap's Writer.add_message (benchmarks/bench_bag_writer.py)."""
    sys.path.insert(0, str(HERE))
    import bench_bag_writer as bw

    payload = bytes(84)  # a PlantState
    with tempfile.TemporaryDirectory() as tmp:
        ours = min((bw.bench_bag_writer(bw.BagWriter, n, payload, Path(tmp), "none")[0] for _ in range(3)),
                   key=lambda c: c.cpu)
        theirs = min((bw.bench_mcap(n, payload, Path(tmp), "none") for _ in range(3)), key=lambda c: c.cpu)
    return {"ours_us": ours.cpu, "mcap_writer_us": theirs.cpu, "messages": n}


def readers(bag: Path, repeat: int = 3) -> dict:
    from hdd_tools.bag import read_series
    from rosbags.highlevel import AnyReader

    ours, theirs = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        series = read_series(bag, list(LOOP_TOPICS))
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        with AnyReader([bag]) as reader:
            conns = [c for c in reader.connections if c.topic in LOOP_TOPICS]
            decoded = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages(connections=conns)]
        theirs.append(time.perf_counter() - t0)
    n_ours = sum(len(next(iter(s.values()))) for s in series.values())
    assert n_ours == len(decoded), (n_ours, len(decoded))
    return {"messages": len(decoded), "read_series_s": min(ours), "rosbags_s": min(theirs),
            "bag_bytes": sum(f.stat().st_size for f in bag.iterdir())}


# ----------------------------------------------------------------------------------------- report
def _fmt(x: float | None, unit: str = "") -> str:
    return format_number(x, 3, plain_from=100, thousands=True, unit=unit)


def table(res: dict) -> list[tuple[str, str, str, str]]:
    pp = res["ping_pong"]
    rows = []
    for key, v in pp.items():
        rows.append((f"bare ping-pong {key}", f"{_fmt(v['round_trips_per_s'])} rt/s, p50 {_fmt(v['p50_us'])} us, "
                     f"p99 {_fmt(v['p99_us'])} us, CPU {_fmt(v['cpu_pct'])}%"
                     + (f"+{_fmt(v['peer_cpu_pct'])}%" if v.get("peer_cpu_pct") is not None else ""), "-", "-"))
    two, one = pp["two_process_reliable"]["round_trips_per_s"], pp["one_process_reliable"]["round_trips_per_s"]
    two_raw = pp.get("two_process_reliable_raw", {}).get("round_trips_per_s")
    one_raw = pp.get("one_process_reliable_raw", {}).get("round_trips_per_s")
    # layout -> (limit, its name, the raw-bytes ping-pong of the same layout)
    limits = {"two": (two, "2-proc reliable ping-pong", two_raw), "three": (two, "2-proc reliable ping-pong", two_raw),
              "composed": (one, "1-proc reliable ping-pong", one_raw),
              "composed-dds": (one, "1-proc reliable ping-pong", one_raw)}
    for key, v in res["lock_step"].items():
        if "error" in v:
            rows.append((f"lock-step {key}", "FAILED: " + v["error"][:80], "-", "-"))
            continue
        limit, limit_name, raw_limit = limits[key.split("_")[0]]
        extra = (f", round trip p50 {_fmt(v['round_trip_p50_us'])} us p99 {_fmt(v['round_trip_p99_us'])} us"
                 if "round_trip_p50_us" in v else "")
        raw_ratio = f" ({v['samples_per_s'] / raw_limit:.2f} of raw-bytes ping-pong)" if raw_limit else ""
        rows.append((f"lock-step {key}", f"{_fmt(v['samples_per_s'])} samples/s{extra}, "
                     f"CPU {_fmt(v['cpu_pct_of_one_core_incl_startup'])}%",
                     f"{_fmt(limit)} rt/s ({limit_name})", f"{v['samples_per_s'] / limit:.3f}{raw_ratio}"))
    for key, v in res["lock_step"].items():
        if key.startswith("two_process") and "error" not in v:
            rows.append((f"target: {key} >= 0.90 x 2-proc ping-pong", _fmt(v["samples_per_s"]),
                         f"{_fmt(0.9 * two)} (0.90 x {_fmt(two)})", f"{v['samples_per_s'] / two:.3f}"))
        if key.startswith("composed_") and key.endswith("_rec") and "error" not in v:
            rows.append((f"target: {key} >= 20,000 samples/s", _fmt(v["samples_per_s"]), "20,000",
                         f"{v['samples_per_s'] / 20000:.3f}"))
    sims = res["simulators"]
    for key, v in sims.items():
        if key.startswith("batch"):
            rows.append((f"{key} ({v['runs']} runs x {v['samples']})", f"{_fmt(v['samples_per_s'])} samples/s",
                         "5,000,000 (target)", f"{v['samples_per_s'] / 5e6:.3f}"))
        elif not key.endswith("_interpreted"):
            rows.append((key + " (1 run)", f"{_fmt(v['samples_per_s'])} samples/s", "-", "-"))
    for key, v in sims.items():
        if key.endswith("_interpreted"):
            compiled = sims[key.replace("_interpreted", "")]["samples_per_s"]
            rows.append((f"{key.replace('_interpreted', '')}: compiled kernels vs NUMBA_DISABLE_JIT=1",
                         f"{_fmt(compiled)} samples/s", f"{_fmt(v['samples_per_s'])} samples/s (interpreted)",
                         f"{compiled / v['samples_per_s']:.1f}x faster"))
    w = res.get("bag_writer")
    if w:
        rows.append((f"BagWriter.write vs mcap Writer.add_message ({w['messages']} msgs, CPU)",
                     f"{w['ours_us']:.2f} us/msg", f"{w['mcap_writer_us']:.2f} us/msg (mcap)",
                     f"{w['mcap_writer_us'] / w['ours_us']:.1f}x faster"))
    r = res.get("readers")
    if r:
        rows.append((f"read_series vs rosbags AnyReader ({r['messages']} msgs, {r['bag_bytes'] / 1e6:.1f} MB)",
                     f"{r['read_series_s'] * 1e3:.0f} ms", f"{r['rosbags_s'] * 1e3:.0f} ms (rosbags)",
                     f"{r['rosbags_s'] / r['read_series_s']:.1f}x faster"))
    return rows


def positive_int(text: str) -> int:
    """An argparse type: a count of at least 1 (0 samples or rounds would time nothing and divide by zero)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--_ponger":
        return ponger_main(argv[1], int(argv[2]), argv[3] == "raw")
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=positive_int, default=20000, help="lock-step samples per run (%(default)s)")
    parser.add_argument("--round-trips", type=positive_int, default=8000, help="ping-pong round trips (%(default)s)")
    parser.add_argument("--runs", type=positive_int, default=4096,
                        help="batch-simulator runs (%(default)s: the batch simulator's chunk; bench_batch.py sweeps)")
    parser.add_argument("--quick", action="store_true", help="short runs (a smoke test of the suite)")
    parser.add_argument("--json", default=str(HERE / "results.json"), help="output JSON (%(default)s)")
    args = parser.parse_args(argv)
    if args.quick:
        args.samples, args.round_trips, args.runs = 1000, 1000, 256
    from hdd_tools.rostools.ros_domain import ensure_own_domain

    domain = ensure_own_domain()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    res: dict = {"machine": {"python": platform.python_version(), "cores": os.cpu_count(),
                             "load_avg_start": os.getloadavg(), "ros_domain_id": domain,
                             "time": time.strftime("%Y-%m-%d %H:%M:%S")},
                 "args": vars(args), "ping_pong": {}, "lock_step": {}}
    for layout in ("two_process", "one_process"):
        for rel, raw in (("reliable", False), ("best_effort", False), ("reliable", True)):
            key = f"{layout}_{rel}" + ("_raw" if raw else "")
            print(f"ping-pong {key} ...", file=sys.stderr, flush=True)
            res["ping_pong"][key] = ping_pong(layout, rel, args.round_trips, raw=raw)
    with tempfile.TemporaryDirectory(prefix="bench_loop_") as tmp_name:
        tmp = Path(tmp_name)
        for controller in ("pd", "rise_nn"):
            for key, layout, record in (("two_process", "graph", False), ("three_process", "graph", True),
                                        ("composed", "composed", False), ("composed", "composed", True),
                                        ("composed-dds", "composed-dds", False), ("composed-dds", "composed-dds", True)):
                name = f"{key}_{controller}_{'rec' if record else 'norec'}"
                print(f"lock-step {name} ...", file=sys.stderr, flush=True)
                try:
                    res["lock_step"][name] = lock_step(layout, controller, args.samples, record, tmp)
                except Exception as exc:  # noqa: BLE001 - one failed layout must not lose the others
                    print(f"  FAILED: {exc}", file=sys.stderr, flush=True)
                    res["lock_step"][name] = {"error": str(exc)[:300]}
        print("simulators ...", file=sys.stderr, flush=True)
        res["simulators"] = simulators(20000 if not args.quick else 2000, args.runs, 400)
        res["simulators"].update(interpreted_simulator(20000 if not args.quick else 2000))
        print("bag writer ...", file=sys.stderr, flush=True)
        res["bag_writer"] = bag_writer(100_000 if not args.quick else 10_000)
        bags = [v["bag"] for k, v in res["lock_step"].items() if v.get("bag") and "rise_nn" in k]
        if bags:
            big = Path(bags[-1])
            print(f"readers on {big} ...", file=sys.stderr, flush=True)
            res["readers"] = readers(big)
        for v in res["lock_step"].values():
            v.pop("bag", None)
    res["machine"]["load_avg_end"] = os.getloadavg()
    rows = table(res)
    res["table"] = [dict(zip(("measurement", "ours", "limit", "ratio"), r)) for r in rows]
    w = [max(len(r[i]) for r in rows + [("measurement", "ours", "limit", "ratio")]) for i in range(4)]
    print("| " + " | ".join(h.ljust(w[i]) for i, h in enumerate(("measurement", "ours", "limit", "ratio"))) + " |")
    print("|" + "|".join("-" * (x + 2) for x in w) + "|")
    for r in rows:
        print("| " + " | ".join(c.ljust(w[i]) for i, c in enumerate(r)) + " |")
    Path(args.json).write_text(json.dumps(res, indent=1))
    print(f"\nload average {res['machine']['load_avg_start']} -> {res['machine']['load_avg_end']}; "
          f"JSON: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
