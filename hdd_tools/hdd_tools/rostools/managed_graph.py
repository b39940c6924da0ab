"""Many runs through one plant, one controller and one recorder process, the nodes driven through their lifecycle
transitions.

The study's main job runs dozens of configurations. Starting a plant, a controller and a recorder per run costs
process start-up, discovery and the plant's fault.discovery_wait (3.5 s) each time. Here they are started once, the
nodes managed (autostart:=false, docs/lifecycle.md), the recorder serving one bag after another (recorder_node
--serve, standins/bag_switch.py), and each run is: the recorder told to open the run's bag while the run's
parameters are set on both nodes (they are inactive; every request in flight at once), activate the controller,
activate the plant; the plant runs num_samples samples from sample 0 on a fresh model and goes back to inactive;
the recorder closes the bag once it holds every sample, while the controller is deactivated. Each node re-reads its parameters at activate and starts from its initial state,
with a fresh fault writer, so each run's bag equals the bag of freshly started nodes
(tests/graph/test_study_nodes_once.py). Every wait is for an event: a service's answer, a line of the plant's log
(read as it grows), the recorder's answer on its stdout.

Read-only parameters (sample_time, plant_model, executor, ...) cannot change on a running node: a run whose
read-only values differ from the running nodes' starts a new pair (the study's two sample times: two pairs); the
recorder stays. After a run that ended without every sample the recorder closes the bag with what it holds (a
close request); it is started again only when it does not answer.
The nodes are driven from a hidden rclpy node in the calling process (rostools/node_client.py).
"""
from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

from hdd_controller_pkg import parameters as controller_parameters
from hdd_plant_pkg import parameters as plant_parameters

from hdd_tools.engine.run_config import RunConfig, run_info
from hdd_tools.rostools.graph_runner import (EXIT_MEANING, RECORDED, Process, RunFailed, RunResult, check_bag,
                                             die_with_parent, executable, rate_from_log, round_trip_from_log)
from hdd_tools.rostools.node_client import SERVICE_TIMEOUT, NodeClient
from hdd_tools.rostools.processes import terminate
from hdd_tools.standins.bag_switch import CLOSE_REQUEST, ERROR, IDLE, parse_reply, request_line

NODES = {"plant": "/hdd_plant", "controller": "/hdd_controller"}
READ_ONLY = {
    "plant": {s.name for s in (*plant_parameters.PARAMETERS, *plant_parameters.NODE_PARAMETERS) if s.read_only},
    "controller": {s.name for s in (*controller_parameters.PARAMETERS, *controller_parameters.NODE_PARAMETERS)
                   if s.read_only},
}
FIXED = {"wait_for_recorder", "autostart"}  # set on the command line of the managed processes
RUN_END = "ended with exit code "  # the managed plant's line at the end of each run (plant_node._finish)


class _Recorder:
    """The recorder process of every run (recorder_node --serve): bags switched over its stdin, its answers read
    from its stdout by a thread (standins/bag_switch.py), its log in ``log``."""

    def __init__(self, start: Callable[..., Process], log: Path) -> None:
        self.proc = start("recorder", [sys.executable, "-m", "hdd_tools.standins.recorder_node", *RECORDED,
                                       "--serve"], log, control=True)
        self.replies: queue.Queue[tuple[str, str, int]] = queue.Queue()
        threading.Thread(target=self._read, name="recorder-replies", daemon=True).start()

    def _read(self) -> None:
        assert self.proc.popen.stdout is not None
        for line in self.proc.popen.stdout:
            reply = parse_reply(line)
            if reply[0]:  # anything else a library printed is no answer
                self.replies.put(reply)
        self.replies.put(("", "exited", 0))

    def _next(self, deadline: float, what: str) -> tuple[str, str, int]:
        try:
            reply = self.replies.get(timeout=max(deadline - time.monotonic(), 0.0))
        except queue.Empty:
            raise RunFailed(f"recorder: {what} not within the run's timeout: {self.proc.last_lines()}") from None
        if reply[0] in ("", ERROR):
            raise RunFailed(f"recorder: {reply[1]} (code {self.proc.popen.poll()}): {self.proc.last_lines()}")
        return reply

    def _send(self, line: str) -> None:
        assert self.proc.popen.stdin is not None
        try:
            self.proc.popen.stdin.write(line)
            self.proc.popen.stdin.flush()
        except OSError as exc:  # BrokenPipeError: it died
            raise RunFailed(f"recorder: {exc}: {self.proc.last_lines()}") from None

    def open(self, bag: Path, info: Path, samples: int) -> Callable[[float], None]:
        """Ask the recorder to record into ``bag``; returns the wait (until a deadline) for it to record there."""
        self._send(request_line(bag, info, samples))

        def recording(deadline: float) -> None:
            self._next(deadline, f"opening {bag}")
        return recording

    def close(self, deadline: float) -> None:
        """A run ended without every sample: the bag open now (if any) is finalised with what it holds. Its
        subscriptions stay: a new recorder would get the plant's last fault event again (transient local)."""
        self._send(CLOSE_REQUEST)
        while self._next(deadline, "closing the bag")[0] != IDLE:
            pass  # the closed line of the bag, if it closed itself or was open

    def closed(self, deadline: float) -> int:
        """Waits until the recorder finalised the bag (it holds every sample); its code (0, or 3: disk full)."""
        return self._next(deadline, "closing the bag")[2]

    def stop(self) -> int:
        if self.proc.popen.stdin is not None:
            try:
                self.proc.popen.stdin.close()  # end of its requests: it finalises what is open and exits
            except OSError:
                pass
        return terminate(self.proc.popen)


class ManagedGraph:
    """Context manager: one managed plant and controller (restarted only for other read-only values) and one
    recorder for many runs."""

    def __init__(self, work_dir: Path, env: dict[str, str] | None = None, timeout: float = 600.0) -> None:
        self.work_dir, self.timeout = Path(work_dir), timeout
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.env["PYTHONUNBUFFERED"] = "1"
        self.processes: dict[str, Process] = {}
        self.fixed: dict[str, dict[str, object]] = {}  # the running nodes' read-only values
        self.values: dict[str, dict[str, object]] = {}  # the running nodes' other values, as last set
        self.client: NodeClient | None = None
        self.recorder: _Recorder | None = None
        self.pairs = 0  # plant/controller pairs started
        self.recorders = 0  # recorder processes started (one, unless a run failed)

    def __enter__(self) -> ManagedGraph:
        domain = self.env.get("ROS_DOMAIN_ID", "").strip()  # the nodes' domain: the client calls them there
        self.client = NodeClient(int(domain) if domain else None)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stop_nodes()
        self._stop_recorder()
        if self.client is not None:
            self.client.close()
            self.client = None

    # --- the node processes
    def _start(self, name: str, cmd: list[str], log: Path, control: bool = False) -> Process:
        """``control``: stdin and stdout are pipes to this process (the recorder's bag switch), stderr the log."""
        log.parent.mkdir(parents=True, exist_ok=True)
        pipe = subprocess.PIPE if control else None
        with open(log, "wb") as out:
            popen = subprocess.Popen(cmd, stdout=pipe or out, stderr=out if control else subprocess.STDOUT,
                                     stdin=pipe or subprocess.DEVNULL, env=self.env, start_new_session=True,
                                     preexec_fn=die_with_parent(os.getpid()), text=control or None)
        return Process(name, popen, log)

    def _stop_nodes(self) -> None:
        for proc in self._signal_nodes():
            terminate(proc.popen)

    def _signal_nodes(self) -> list[Process]:
        """Tell the running pair to exit (SIGTERM) and forget it; returns its processes, to wait for."""
        # Both at once: each node's writers wait for the other's acknowledgements before it exits, and a reader that
        # leaves counts as having acknowledged.
        procs = [self.processes.pop(name) for name in ("plant", "controller") if name in self.processes]
        for proc in procs:
            if proc.popen.poll() is None:
                proc.popen.send_signal(signal.SIGTERM)
        self.fixed, self.values = {}, {}
        return procs

    def _close_recording(self, deadline: float) -> None:
        """The recorder closes the bag and stays (started again only if it does not answer)."""
        if self.recorder is None:
            return
        try:
            self.recorder.close(deadline)
        except RunFailed:
            self._stop_recorder()

    def _stop_recorder(self) -> None:
        if self.recorder is not None:
            self.recorder.stop()
            self.recorder = None

    def _read_only_values(self, cfg: RunConfig) -> dict[str, dict[str, object]]:
        return {"plant": {n: cfg.plant[n] for n in sorted(READ_ONLY["plant"] - FIXED)},
                "controller": {n: cfg.controller[n] for n in sorted(READ_ONLY["controller"] - FIXED)}}

    def _ensure_nodes(self, cfg: RunConfig, params: Path) -> bool:
        """Start a node pair for ``cfg``'s read-only values unless the running one has them; True if started."""
        fixed = self._read_only_values(cfg)
        if fixed == self.fixed and all(p.popen.poll() is None for p in self.processes.values()):
            return False
        # The new processes start (imports, their nodes made unconfigured) while the old ones exit; the new ones are
        # configured, and make their loop topics, once the old ones are gone from the graph (a clean exit leaves it).
        leaving = self._signal_nodes()
        self.pairs += 1
        logs = self.work_dir / "logs"
        managed = ["-p", "autostart:=false", "-p", "wait_for_recorder:=true"]
        self.processes["controller"] = self._start(
            "controller", [executable("hdd_controller_pkg", "controller"), "--ros-args", "--params-file", str(params),
                           *managed], logs / f"controller.{self.pairs}.log")
        self.processes["plant"] = self._start(
            "plant", [executable("hdd_plant_pkg", "plant"), "--ros-args", "--params-file", str(params), *managed],
            logs / f"plant.{self.pairs}.log")
        for proc in leaving:
            terminate(proc.popen)
        assert self.client is not None
        self.client.transitions([NODES["controller"], NODES["plant"]], "configure")  # each warms its kernels
        self.fixed = fixed
        self.values = {"plant": self._settable("plant", cfg.plant), "controller": self._settable("controller",
                                                                                                  cfg.controller)}
        return True

    def _ensure_recorder(self) -> _Recorder:
        if self.recorder is None or self.recorder.proc.popen.poll() is not None:
            self.recorders += 1
            self.recorder = _Recorder(self._start, self.work_dir / "logs" / f"recorder.{self.recorders}.log")
        return self.recorder

    def _settable(self, name: str, values: dict[str, object]) -> dict[str, object]:
        return {k: v for k, v in values.items() if k not in READ_ONLY[name] and k not in FIXED}

    # --- one run
    def run(self, cfg: RunConfig, run_dir: Path, check: bool = True) -> RunResult:
        """Run ``cfg`` with its bag in ``run_dir/bag``, as graph_runner.GraphRun(record=True) does. ``check``: the
        bag's message counts checked here (graph_runner.check_bag); else the caller checks them (the study does,
        beside the next run)."""
        run_dir = Path(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        params = run_dir / "params.yaml"
        params.write_text(cfg.params_yaml())
        info = run_dir / "run_info.json"
        info.write_text(json.dumps(run_info(cfg, mode="node_graph"), indent=1, sort_keys=True))
        t0 = time.monotonic()
        deadline = t0 + self.timeout
        phases = _Phases()
        recorder = self._ensure_recorder()
        if self._ensure_nodes(cfg, params):
            phases.mark("pair_start")
        assert self.client is not None
        plant = self.processes["plant"]
        log_start = plant.log.stat().st_size  # this run's lines come after
        bag = run_dir / "bag"
        clean = False
        try:
            # The recorder opens the bag while the parameters are set: their /parameter_events come before the bag's
            # first /clock, which a served bag leaves out (recorder_node), as when they came before it was open.
            recording = recorder.open(bag, info, cfg.num_samples)
            answers, wanted = [], {}
            for name, values in (("controller", cfg.controller), ("plant", cfg.plant)):
                # Only what differs from the values the node holds: it re-reads them all at activate.
                wanted[name] = self._settable(name, values)
                held = self.values[name]
                changed = {k: v for k, v in wanted[name].items()
                           if k not in held or type(held[k]) is not type(v) or held[k] != v}
                if changed:
                    answers.append(self.client.begin_set_parameters(NODES[name], changed))
            for answered in answers:
                answered()
            self.values.update(wanted)
            phases.mark("parameters")
            recording(deadline)
            phases.mark("recorder_open")
            # In this order, after the bag is open: the controller's "ready" line is in the bag's /rosout, and it
            # answers the plant's sample 0.
            self.client.transition(NODES["controller"], "activate")
            self.client.transition(NODES["plant"], "activate")
            phases.mark("activate")
            end = _RunEnd(plant.log, log_start)
            while end.code() is None:
                for proc in (plant, self.processes["controller"], recorder.proc):
                    if proc.popen.poll() is not None:
                        raise RunFailed(f"{proc.name} exited early with code {proc.popen.returncode}: "
                                        f"{proc.last_lines()}", {proc.name: proc.popen.returncode}, bag)
                if time.monotonic() > deadline:
                    raise RunFailed(f"run timed out after {self.timeout:g} s: {plant.last_lines()}", {}, bag)
                time.sleep(0.01)
            phases.mark("run")
            code = end.code()
            run_log = run_dir / "logs" / "plant.log"
            run_log.parent.mkdir(parents=True, exist_ok=True)
            run_log.write_bytes(end.text().encode())
            samples = _samples(run_log)
            codes = {"plant": int(code or 0)}
            if samples == cfg.num_samples and code == 0:
                # The controller's deactivation logs nothing and keeps its loop writers: it goes on beside the close.
                deactivated = self.client.begin_transition(NODES["controller"], "deactivate")
                codes["recorder"] = recorder.closed(deadline)  # it holds every sample: it closes the bag itself
                clean = True
                phases.mark("recorder_close")
                deactivated()
            else:
                self.client.transition(NODES["controller"], "deactivate")
            phases.mark("deactivate")
        finally:
            if not clean:  # it would wait for samples that never come: it finalises what it holds
                self._close_recording(time.monotonic() + SERVICE_TIMEOUT)
                if self.processes.get("controller") is not None and self.processes["controller"].popen.poll() is None:
                    if self.client.state(NODES["controller"]) == "active":
                        self.client.transition(NODES["controller"], "deactivate")
        codes.setdefault("recorder", 0)
        failed = {name: c for name, c in codes.items() if c != 0}
        if failed:
            name = "plant" if "plant" in failed else next(iter(failed))
            meaning = f" ({EXIT_MEANING[failed[name]]})" if name == "plant" and failed[name] in EXIT_MEANING else ""
            raise RunFailed(f"{name} ended with code {failed[name]}{meaning}", codes, bag)
        if check:
            check_bag(bag, samples)
            phases.mark("check_bag")
        return RunResult(cfg, run_dir, bag, time.monotonic() - t0, rate_from_log(run_log), codes, 0,
                         round_trip_from_log(run_log), phases.spent)


class _Phases:
    """Wall time spent in each step of a run, from one mark to the next."""

    def __init__(self) -> None:
        self.last = time.monotonic()
        self.spent: dict[str, float] = {}

    def mark(self, step: str) -> None:
        now = time.monotonic()
        self.spent[step] = self.spent.get(step, 0.0) + now - self.last
        self.last = now


class _RunEnd:
    """The plant log's lines of one run, read as they come (from byte ``start``), and its exit code once it ended."""

    def __init__(self, log: Path, start: int) -> None:
        self.log, self.offset, self.data = log, start, b""
        self.ended: int | None = None

    def text(self) -> str:
        return self.data.decode(errors="replace")

    def code(self) -> int | None:
        if self.ended is None and os.stat(self.log).st_size > self.offset:  # polled: nothing read while it waits
            with open(self.log, "rb") as f:
                f.seek(self.offset)
                new = f.read()
            self.offset += len(new)
            self.data += new
            _, found, rest = self.text().rpartition(RUN_END)
            if found and ";" in rest:  # the whole line is there
                self.ended = int(rest.split(";")[0].strip())
        return self.ended


def _samples(log: Path) -> int:
    for line in reversed(log.read_text(errors="replace").splitlines()):
        if "run complete: " in line:
            return int(line.split("run complete: ")[1].split(" samples")[0])
    return -1
