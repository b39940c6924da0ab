"""The rogue experiment: a rogue answering every measurement with u = -3 V beside a PD step run of 20,000 samples.

Runs, on one ROS domain of its own: the run without a rogue (the band the head would have), then the same run with
the rogue started once the loop runs, with fault.commander_action = stop (default) and = hold, and with the rogue
started before the loop. For each: the detection (fault event), the window (samples between the rogue's first
message and the detection), the rogue commands the plant applied (applied command != the controller's for that
sample), and the head position after the detection against the band of the run without the rogue.

    source bringup_scripts/env.sh && python bringup_scripts/run_rogue_experiment.py [--out output/rogue] [-n 20000]
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
ROGUE = REPO / "tests" / "graph" / "test_rogue.py"


def scenario(out: Path, n: int, extra: list[str]) -> subprocess.Popen:
    cmd = [sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--scenario", "step", "--controller",
           "pd", "-p", f"num_samples:={n}", *sum((["-p", e] for e in extra), []), "--out", str(out)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def start_rogue(log: Path, u: float) -> subprocess.Popen:
    with open(log, "w") as f:
        p = subprocess.Popen([sys.executable, str(ROGUE), "commander", repr(u)], stdout=f, stderr=subprocess.STDOUT,
                             start_new_session=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    while "rogue up" not in log.read_text():
        time.sleep(0.02)
    return p


def stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        p.wait(30)


def analyse(name: str, out: Path, rogue_log: Path | None, base_q: np.ndarray | None, u_rogue: float) -> dict:
    from hdd_interfaces.msg import FaultEvent
    from hdd_tools.bag import open_bag, read_series
    from rclpy.serialization import deserialize_message

    bag = out / "bag"
    events = [deserialize_message(d, FaultEvent) for d in open_bag(bag).raw("/hdd/fault").data]
    guard = [e for e in events if e.kind in ("several_publishers", "second_publisher", "publisher_replaced")]
    s = read_series(bag)
    st, ctrl = s["/hdd/plant_state"], s["/hdd/controller_state"]
    k, u = st["sample"][1:] - 1, st["u_applied"][1:]  # command of sample k, applied over [t_k, t_k+1)
    ctrl_u = dict(zip(ctrl["sample"].tolist(), ctrl["u"].tolist()))
    rogue_applied = int(sum(1 for a, b in zip(k.tolist(), u.tolist()) if ctrl_u.get(a) != b and b == u_rogue))
    first = None
    if rogue_log is not None:
        for line in rogue_log.read_text().splitlines():
            if line.startswith("rogue first"):
                first = int(line.rsplit(" ", 1)[1])
    cmd = s["/hdd/command"]
    recorded = cmd["sample"][cmd["u"] == u_rogue]
    rogue_cmds = [c for c in recorded.tolist() if ctrl_u.get(c) != u_rogue]
    firsts = [f for f in ([first] if first is not None else []) + ([min(rogue_cmds)] if rogue_cmds else [])]
    row = {"run": name, "samples run": int(st["sample"].size), "fault events": len(events)}
    if guard:
        ev = guard[0]
        row.update(detected=f"{ev.kind} / {ev.action} at sample {ev.sample}",
                   window=max(0, ev.sample - min(firsts)) if firsts else 0)
        row["publishers"] = "; ".join(ev.publishers)
        q = st["q"]
        after = st["sample"] >= ev.sample
        if base_q is not None and after.any():
            lo, hi = base_q[int(ev.sample):].min(), base_q[int(ev.sample):].max()
            row["q after detection [um]"] = f"{q[after].min() * 1e6:.4f}..{q[after].max() * 1e6:.4f}"
            row["band without rogue [um]"] = f"{lo * 1e6:.4f}..{hi * 1e6:.4f}"
            row["in band"] = bool(q[after].min() >= lo and q[after].max() <= hi)
    row["rogue commands applied"] = rogue_applied
    row["min q [um]"] = f"{st['q'].min() * 1e6:.4f}" if st["q"].size else "-"
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="output/rogue", help="output directory (%(default)s)")
    ap.add_argument("-n", type=int, default=20000, help="samples per run (%(default)s)")
    ap.add_argument("--u", type=float, default=-3.0, help="the rogue's command [V] (%(default)s)")
    args = ap.parse_args()
    from hdd_tools.bag import read_series
    from hdd_tools.rostools.ros_domain import ensure_own_domain

    ensure_own_domain("run_rogue_experiment")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    base = out / "no_rogue"
    scenario(base, args.n, []).communicate()
    base_q = read_series(base / "bag")["/hdd/plant_state"]["q"]
    rows.append(analyse("no rogue", base, None, None, args.u))
    for name, extra, before in (("rogue mid-run, stop", [], False),
                                ("rogue mid-run, hold", ["fault.commander_action:=hold"], False),
                                ("rogue before the loop, stop", [], True)):
        run_dir = out / name.replace(" ", "_").replace(",", "")
        log = out / f"{run_dir.name}.rogue.log"
        rogue = start_rogue(log, args.u) if before else None
        sc = scenario(run_dir, args.n, extra)
        if rogue is None:
            plant_log = run_dir / "logs" / "plant.log"
            while not (plant_log.exists() and "starting" in plant_log.read_text()):
                time.sleep(0.02)
            time.sleep(0.3)  # let the loop run a little first (only where the rogue comes in, not a measurement)
            rogue = start_rogue(log, args.u)
        sc.communicate()
        stop(rogue)
        rows.append(analyse(name, run_dir, log, base_q, args.u))
    for row in rows:
        print(" | ".join(f"{k}: {v}" for k, v in row.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
