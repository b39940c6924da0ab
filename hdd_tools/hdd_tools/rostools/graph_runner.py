"""Run one RunConfig through the node graph: recorder, controller and plant as separate OS processes.

Order: recorder (if recording), controller, plant; the plant waits until its peers are matched (and, when
recording, the recorder), runs `num_samples` samples and exits. Then the controller and recorder get SIGTERM
(rclpy turns it into a clean shutdown; the recorder finalises the bag). Every process started is stopped,
whatever happens: on error, timeout, or SIGINT/SIGTERM to the caller. No rclpy import here.

If the caller dies without stopping them (kill -9), the kernel sends each child SIGTERM (PR_SET_PDEATHSIG, set in
the child before it runs the node): the nodes stop and the recorder finalises its bag. The signal comes when the
thread that started the child ends, so a GraphRun must be run by a thread that outlives it (any thread that
calls run() and waits for it does).

Faults (docs/faults.md): the plant exits 4 when a fault stopped the run and 5 when it ran every sample but
applied its safe action on some; both raise RunFailed (with the exit codes), unless `restart_controller` asked for
the controller to be restarted when it dies, in which case a completed run (5) is a result. A controller that exits
0 during the run (stopped from outside: it left the graph, and the plant would pause for a new one,
docs/lifecycle.md) ends the run with RunFailed. Shared-memory files a
killed child left in /dev/shm are removed (`fastdds shm clean`).
"""
from __future__ import annotations

import ctypes
import ctypes.util
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hdd_common.display import DISPLAY_TOPIC_REGEX
from hdd_common.topics import CLOCK, LOOP_TOPICS, MEASUREMENT, PLANT_STATE
from hdd_tools.engine.run_config import RunConfig, run_info
from hdd_tools.rostools.processes import terminate


# The nodes' lifecycle transitions (docs/lifecycle.md): which of them fall inside a recording depends on who drives
# them and when, so a run's bag leaves them out, as it leaves out the display mirrors.
TRANSITION_EVENT_REGEX = "^/hdd_(plant|controller)/transition_event$"


# What a bringup run records (multi-process, composed and the main job's recorder): every topic, the Seek action's
# hidden feedback and status too, but not the display mirrors (hdd_common.display: which samples they carry
# depends on wall time, so a bag of the same seed would differ) nor the nodes' lifecycle transition events.
RECORDED = ["-a", "--include-hidden-topics", "--exclude-regex", f"{DISPLAY_TOPIC_REGEX}|{TRANSITION_EVENT_REGEX}",
            "--use-sim-time"]


def recorder_args(bag: Path, info: Path, samples: int) -> list[str]:
    """`ros2 bag record` arguments of a bringup run's recorder (RECORDED into ``bag``)."""
    return [*RECORDED, "-o", str(bag), "--run-info", str(info), "--expect-samples", str(samples)]


class RunFailed(RuntimeError):
    """The run did not complete: one line naming the process and its last log line."""

    def __init__(self, message: str, exit_codes: dict[str, int] | None = None, bag: Path | None = None) -> None:
        super().__init__(message)
        self.exit_codes = dict(exit_codes or {})
        self.bag = bag


# Plant exit codes (hdd_plant_pkg.plant_node): what each non-zero code means, for the messages.
EXIT_MEANING = {2: "refused its input", 3: "no controller at start-up", 4: "stopped by a fault",
                5: "completed with faults (safe commands applied)"}


PR_SET_PDEATHSIG = 1  # linux/prctl.h
_LIBC = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)  # loaded before any fork


def die_with_parent(parent_pid: int) -> Callable[[], None]:
    """A Popen preexec_fn: the child gets SIGTERM when its parent dies (also if it already died meanwhile)."""

    def in_child() -> None:
        _LIBC.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        if os.getppid() != parent_pid:  # the parent died between fork and prctl
            os.kill(os.getpid(), signal.SIGTERM)

    return in_child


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
    restarts: int = 0  # controller restarts (restart_controller)
    round_trip_us: tuple[float, float] = (math.nan, math.nan)  # p50, p99: measurement published -> command received
    phases: dict[str, float] = field(default_factory=dict)  # s spent in each step of the run (managed_graph)


class GraphRun:
    """Context manager owning the processes of one run."""

    def __init__(self, cfg: RunConfig, run_dir: Path, record: bool = True, env: dict[str, str] | None = None,
                 timeout: float = 300.0, restart_controller: int = 0,
                 wrap: Callable[[str, list[str]], list[str]] | None = None) -> None:
        """``wrap(name, cmd)``: the command that really starts process ``name`` (e.g. in a network namespace,
        hdd_tools.rostools.two_hosts); it must exec the node, so that signals reach it."""
        self.cfg, self.run_dir, self.record, self.timeout = cfg, Path(run_dir), record, timeout
        self.wrap = wrap
        self.restart_controller = restart_controller  # how many times a dead controller is started again
        self.restarts = 0
        self.killed = False  # some child died from SIGKILL: its shared-memory files need cleaning
        self.shm_before: set[str] | None = None  # Fast-DDS files in /dev/shm before the first child started
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.env["PYTHONUNBUFFERED"] = "1"
        self.processes: list[Process] = []

    def __enter__(self) -> GraphRun:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()

    def _start(self, name: str, cmd: list[str]) -> Process:
        if self.shm_before is None:
            self.shm_before = shm_names()
        log = self.run_dir / "logs" / f"{name}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        if self.wrap is not None:
            cmd = self.wrap(name, cmd)
        with open(log, "wb") as out:
            # Own session: a Ctrl-C in the terminal reaches us, and we stop the children in order.
            popen = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=self.env,
                                     start_new_session=True, stdin=subprocess.DEVNULL,
                                     preexec_fn=die_with_parent(os.getpid()))
        proc = Process(name, popen, log)
        self.processes.append(proc)
        return proc

    def stop(self, proc: Process, grace: float = 10.0) -> int:
        code = terminate(proc.popen, grace)
        if code == -signal.SIGKILL:
            self.killed = True
        return code

    def stop_all(self) -> None:
        """Stop every process, the last started first; a second Ctrl-C does not leave any behind."""
        interrupted: BaseException | None = None
        for proc in reversed(self.processes):
            while True:
                try:
                    self.stop(proc)
                    break
                except KeyboardInterrupt as exc:  # keep stopping; re-raised once every process is gone
                    interrupted = exc
        if self.killed:
            self.killed = False
            clean_shm(self.env, self.shm_before)
        if interrupted is not None:
            raise interrupted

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
            recorder = self._start("recorder", [sys.executable, "-m", "hdd_tools.standins.recorder_node",
                                                *recorder_args(bag, info, cfg.num_samples)])
        controller_cmd = [executable("hdd_controller_pkg", "controller"), *ros_args]
        controller = self._start("controller", controller_cmd)
        plant = self._start("plant", [executable("hdd_plant_pkg", "plant"), *ros_args])
        deadline = t0 + self.timeout
        recorder_done: float | None = None
        while plant.popen.poll() is None:
            for other in list(self.processes):
                # The recorder may finish (code 0, every sample held, or all of a run the plant stopped on a fault)
                # just before the plant process exits; one stopped by a signal also exits 0, but then the plant
                # keeps running.
                finished = other.name == "recorder" and other.popen.poll() == 0
                if finished:
                    recorder_done = recorder_done or time.monotonic()
                    # The plant drains for <= 3 s; once it has logged the end of its run, wait for its exit
                    # however long a loaded machine takes (seen > 6 s with 8 runs at a load of 12 on 2 cores).
                    finished = time.monotonic() - recorder_done < 6.0 or _plant_ended(plant.log)
                if other is not plant and other.popen.poll() is not None and not finished:
                    if other.popen.returncode == -signal.SIGKILL:
                        self.killed = True
                    if other is controller and self.restarts < self.restart_controller:
                        self.restarts += 1
                        self.processes.remove(controller)
                        os.replace(controller.log, controller.log.with_suffix(f".{self.restarts}.log"))
                        controller = self._start("controller", controller_cmd)
                        continue
                    if other is controller and other.popen.returncode != 0:
                        continue  # the plant notices (command_timeout), applies its safe action and decides
                    # A controller stopped cleanly (a signal from outside, exit 0) left the graph: the plant would
                    # pause and wait startup_timeout for a new one (docs/lifecycle.md); nobody starts one here.
                    codes = {p.name: p.popen.returncode for p in self.processes if p.popen.poll() is not None}
                    self.stop_all()
                    raise RunFailed(f"{other.name} exited early with code {other.popen.returncode}: "
                                    f"{other.last_lines()}", codes, bag)
            if time.monotonic() > deadline:
                self.stop_all()
                raise RunFailed(f"run timed out after {self.timeout:g} s: {plant.last_lines()}", {}, bag)
            time.sleep(0.02)
        wall = time.monotonic() - t0
        codes = {"plant": plant.popen.returncode}
        if plant.popen.returncode == -signal.SIGKILL:
            self.killed = True
        try:
            samples = samples_from_log(plant.log)  # num_samples may have been changed while running
        except RunFailed:
            samples = -1  # the plant did not complete (killed, fault stop): stop the others, then report
        if self.record:
            # The recorder stops by itself once it holds every configured sample (it may lag the loop); a run
            # shortened or lengthened at run time, or one with samples missing (faults), gets a grace period.
            clean = samples == cfg.num_samples and codes["plant"] == 0
            if clean:
                try:
                    codes["recorder"] = recorder.popen.wait(max(deadline - time.monotonic(), 5.0))
                except subprocess.TimeoutExpired:
                    pass
            # Otherwise it will not stop by itself, and nothing more is on its way from the plant: the plant exits
            # only after its readers acknowledged what it published (its drain). Below, the controller is stopped
            # first (it waits for its own acknowledgements), then the recorder, which writes what already arrived
            # before finalising the bag (ros_runtime's drain). No waiting for the recorder to look idle: that took
            # up to 20 s after a controller was killed.
        for proc in reversed(self.processes):
            if proc is not plant and proc.name not in codes:
                codes[proc.name] = self.stop(proc)
        if self.killed:
            self.killed = False
            clean_shm(self.env, self.shm_before)
        tolerated = {5} if self.restart_controller else set()
        failed = {name: code for name, code in codes.items() if code != 0
                  and not (name == "plant" and code in tolerated)}
        if failed:
            name = "plant" if "plant" in failed else next(iter(failed))
            proc = next(p for p in self.processes if p.name == name)
            meaning = f" ({EXIT_MEANING[failed[name]]})" if name == "plant" and failed[name] in EXIT_MEANING else ""
            raise RunFailed(f"{name} exited with code {failed[name]}{meaning}: {proc.last_lines()}", codes, bag)
        if bag is not None:
            check_bag(bag, samples, with_gaps=codes["plant"] != 0)
        rate = rate_from_log(plant.log)
        return RunResult(cfg, self.run_dir, bag, wall, rate, codes, self.restarts, round_trip_from_log(plant.log))


SHM = Path("/dev/shm")


def shm_names() -> set[str]:
    """Fast-DDS files in /dev/shm (segments, their lock files, port segments and semaphores)."""
    try:
        return {p.name for p in SHM.iterdir() if "fastrtps" in p.name or "fastdds" in p.name}
    except OSError:
        return set()


def shm_in_use() -> set[str]:
    """/dev/shm names a living process maps or holds open (any user's process we may read)."""
    used: set[str] = set()
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/maps", encoding="utf-8", errors="replace") as f:
                used.update(line.split("/dev/shm/")[1].split()[0] for line in f if "/dev/shm/" in line)
            for fd in os.listdir(f"/proc/{pid}/fd"):
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
                if target.startswith("/dev/shm/"):
                    used.add(target[len("/dev/shm/"):].split()[0])
        except OSError:
            continue
    return used


def clean_shm(env: dict[str, str] | None = None, before: set[str] | None = None) -> None:
    """Remove the Fast-DDS shared-memory files a SIGKILLed child left behind.

    `fastdds shm clean` removes the zombie data segments; it leaves the port segments (`fastrtps_port<N>` and
    their `sem.` mutexes) of a killed participant, so those created since `before` (the run's start) that no
    living process maps or holds open are removed too. Files of other runs in use are never touched.
    """
    tool = os.path.join(os.path.dirname(sys.executable), "fastdds")
    if os.path.exists(tool):
        try:
            subprocess.run([tool, "shm", "clean"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           stdin=subprocess.DEVNULL, timeout=30, check=False)
        except (OSError, subprocess.SubprocessError):
            pass
    if before is None:
        return
    new = shm_names() - before
    if not new:
        return
    for name in new - shm_in_use():
        try:
            (SHM / name).unlink()
        except OSError:
            pass


def check_bag(bag: Path, samples: int, with_gaps: bool = False) -> None:
    """Nothing lost: every loop topic holds exactly one message per sample (with_gaps: the plant's topics do, the
    controller's may miss the samples run with the safe command)."""
    from hdd_tools.bag import open_bag

    counts = {name: info.count for name, info in open_bag(bag).topics.items()}
    if with_gaps:
        wrong = {t: counts.get(t, 0) for t in (*LOOP_TOPICS, CLOCK)
                 if counts.get(t, 0) > samples or (t in (CLOCK, MEASUREMENT, PLANT_STATE) and counts.get(t, 0) != samples)}
    else:
        wrong = {t: counts.get(t, 0) for t in (*LOOP_TOPICS, CLOCK) if counts.get(t, 0) != samples}
    if wrong:
        raise RunFailed(f"bag {bag} does not hold {samples} messages per loop topic: {wrong}")


def _plant_ended(log: Path) -> bool:
    """The plant logged the end of its run: every sample run, or a fault whose action stops it."""
    text = log.read_text(errors="replace")
    return "run complete: " in text or any(" fault " in line and line.endswith("-> stop") for line in text.splitlines())


def samples_from_log(log: Path) -> int:
    for line in reversed(log.read_text(errors="replace").splitlines()):
        if "run complete: " in line:
            return int(line.split("run complete: ")[1].split(" samples")[0])
    raise RunFailed(f"plant log {log} has no 'run complete' line")


def rate_from_log(log: Path) -> float:
    # The plant reports "run complete: N samples, R samples/s" (lock-step rate, start-up excluded).
    for line in reversed(log.read_text(errors="replace").splitlines()):
        if "samples/s" in line:
            try:
                return float(line.split("samples, ")[1].split(" samples/s")[0])
            except (IndexError, ValueError):
                break
    return float("nan")


def round_trip_from_log(log: Path) -> tuple[float, float]:
    # "... samples/s, round trip p50 A us p99 B us, ..."
    for line in reversed(log.read_text(errors="replace").splitlines()):
        if "round trip p50 " in line:
            try:
                p50, rest = line.split("round trip p50 ")[1].split(" us p99 ")
                return float(p50), float(rest.split(" us")[0])
            except (IndexError, ValueError):
                break
    return math.nan, math.nan


def run_graph(cfg: RunConfig, run_dir: Path, record: bool = True, timeout: float = 300.0,
              wrap: Callable[[str, list[str]], list[str]] | None = None) -> RunResult:
    """Run one config through the node graph; SIGINT/SIGTERM stop every process before re-raising."""
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _interrupt(signum: int, _frame: object) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    main_thread = threading.current_thread() is threading.main_thread()  # only there can handlers be set
    if main_thread:
        for sig in previous:
            signal.signal(sig, _interrupt)
    try:
        with GraphRun(cfg, run_dir, record, timeout=timeout, wrap=wrap) as graph:
            return graph.run()
    finally:
        if main_thread:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
