"""Run one RunConfig through the node graph: recorder, controller and plant as separate OS processes.

Order: recorder (if recording), controller, plant; the plant waits until its peers are matched (and, when
recording, the recorder), runs `num_samples` samples and exits. Then the controller and recorder get SIGTERM
(rclpy turns it into a clean shutdown; the recorder finalises the bag). Every process started is stopped,
whatever happens: on error, timeout, or SIGINT/SIGTERM to the caller. No rclpy import here.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from hdd_common.topics import CLOCK, LOOP_TOPICS
from hdd_tools.run_config import RunConfig, run_info


class RunFailed(RuntimeError):
    """The run did not complete: one line naming the process and its last log line."""


def executable(package: str, name: str) -> str:
    """Path of `lib/<package>/<name>` in the ament index, as `ros2 run` finds it."""
    from ament_index_python.packages import get_package_prefix

    return os.path.join(get_package_prefix(package), "lib", package, name)


@dataclass
class Process:
    name: str
    popen: subprocess.Popen
    log: Path

    def last_lines(self, n: int = 3) -> str:
        try:
            lines = [ln for ln in self.log.read_text(errors="replace").splitlines() if ln.strip()]
        except OSError:
            return ""
        return " | ".join(lines[-n:])


@dataclass
class RunResult:
    config: RunConfig
    run_dir: Path
    bag: Path | None
    wall_time: float
    samples_per_second: float
    exit_codes: dict[str, int] = field(default_factory=dict)


class GraphRun:
    """Context manager owning the processes of one run."""

    def __init__(self, cfg: RunConfig, run_dir: Path, record: bool = True, env: dict[str, str] | None = None,
                 timeout: float = 300.0) -> None:
        self.cfg, self.run_dir, self.record, self.timeout = cfg, Path(run_dir), record, timeout
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.env["PYTHONUNBUFFERED"] = "1"
        self.processes: list[Process] = []

    def __enter__(self) -> GraphRun:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()

    def _start(self, name: str, cmd: list[str]) -> Process:
        log = self.run_dir / "logs" / f"{name}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        with open(log, "wb") as out:
            # Own session: a Ctrl-C in the terminal reaches us, and we stop the children in order.
            popen = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=self.env,
                                     start_new_session=True, stdin=subprocess.DEVNULL)
        proc = Process(name, popen, log)
        self.processes.append(proc)
        return proc

    def stop(self, proc: Process, grace: float = 10.0) -> int:
        if proc.popen.poll() is None:
            proc.popen.send_signal(signal.SIGTERM)
            try:
                proc.popen.wait(grace)
            except subprocess.TimeoutExpired:
                os.killpg(proc.popen.pid, signal.SIGKILL)
                proc.popen.wait()
        return proc.popen.returncode

    def stop_all(self) -> None:
        for proc in reversed(self.processes):
            self.stop(proc)

    def run(self) -> RunResult:
        cfg = self.cfg
        self.run_dir.mkdir(parents=True, exist_ok=True)
        params = self.run_dir / "params.yaml"
        params.write_text(cfg.params_yaml())
        info = self.run_dir / "run_info.json"
        info.write_text(json.dumps(run_info(cfg, mode="node_graph"), indent=1, sort_keys=True))
        ros_args = ["--ros-args", "--params-file", str(params)]
        if self.record:
            ros_args += ["-p", f"wait_for_recorder:={'true'}"]
        t0 = time.monotonic()
        bag = None
        if self.record:
            bag = self.run_dir / "bag"
            recorder = self._start("recorder", [sys.executable, "-m", "hdd_tools.recorder_node", "-a",
                                                "-o", str(bag), "--use-sim-time", "--run-info", str(info),
                                                "--expect-samples", str(cfg.num_samples)])
        controller = self._start("controller", [executable("hdd_controller_pkg", "controller"), *ros_args])
        plant = self._start("plant", [executable("hdd_plant_pkg", "plant"), *ros_args])
        deadline = t0 + self.timeout
        while plant.popen.poll() is None:
            for other in self.processes:
                # The recorder may finish (code 0, every sample held) just before the plant process exits.
                finished = other.name == "recorder" and other.popen.poll() == 0
                if other is not plant and other.popen.poll() is not None and not finished:
                    self.stop_all()
                    raise RunFailed(f"{other.name} exited early with code {other.popen.returncode}: "
                                    f"{other.last_lines()}")
            if time.monotonic() > deadline:
                self.stop_all()
                raise RunFailed(f"run timed out after {self.timeout:g} s: {plant.last_lines()}")
            time.sleep(0.02)
        wall = time.monotonic() - t0
        codes = {"plant": plant.popen.returncode}
        samples = _samples_from_log(plant.log)  # num_samples may have been changed while running
        if self.record:
            # The recorder stops by itself once it holds every configured sample (it may lag the loop); a run
            # shortened or lengthened at run time gets a grace period instead.
            wait = max(deadline - time.monotonic(), 5.0) if samples == cfg.num_samples else 2.0
            try:
                codes["recorder"] = recorder.popen.wait(wait)
            except subprocess.TimeoutExpired:
                pass
        for proc in reversed(self.processes):
            if proc is not plant and proc.name not in codes:
                codes[proc.name] = self.stop(proc)
        failed = {name: code for name, code in codes.items() if code != 0}
        if failed:
            name = next(iter(failed))
            proc = next(p for p in self.processes if p.name == name)
            raise RunFailed(f"{name} exited with code {failed[name]}: {proc.last_lines()}")
        if bag is not None:
            _check_bag(bag, samples)
        rate = _rate_from_log(plant.log)
        return RunResult(cfg, self.run_dir, bag, wall, rate, codes)


def _check_bag(bag: Path, samples: int) -> None:
    """Nothing lost: every loop topic holds exactly one message per sample."""
    from hdd_tools.bag import open_bag

    counts = {name: info.count for name, info in open_bag(bag).topics.items()}
    wrong = {t: counts.get(t, 0) for t in (*LOOP_TOPICS, CLOCK) if counts.get(t, 0) != samples}
    if wrong:
        raise RunFailed(f"bag {bag} does not hold {samples} messages per loop topic: {wrong}")


def _samples_from_log(log: Path) -> int:
    for line in reversed(log.read_text(errors="replace").splitlines()):
        if "run complete: " in line:
            return int(line.split("run complete: ")[1].split(" samples")[0])
    raise RunFailed(f"plant log {log} has no 'run complete' line")


def _rate_from_log(log: Path) -> float:
    # The plant reports "run complete: N samples, R samples/s" (lock-step rate, start-up excluded).
    for line in reversed(log.read_text(errors="replace").splitlines()):
        if "samples/s" in line:
            try:
                return float(line.split("samples, ")[1].split(" samples/s")[0])
            except (IndexError, ValueError):
                break
    return float("nan")


def run_graph(cfg: RunConfig, run_dir: Path, record: bool = True, timeout: float = 300.0) -> RunResult:
    """Run one config through the node graph; SIGINT/SIGTERM stop every process before re-raising."""
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _interrupt(signum: int, _frame: object) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    main_thread = threading.current_thread() is threading.main_thread()  # only there can handlers be set
    if main_thread:
        for sig in previous:
            signal.signal(sig, _interrupt)
    try:
        with GraphRun(cfg, run_dir, record, timeout=timeout) as graph:
            return graph.run()
    finally:
        if main_thread:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
