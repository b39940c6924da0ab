"""Many runs through one plant and one controller process, driven through their lifecycle transitions.

The study's main job runs dozens of configurations. Starting a plant and a controller per run costs process start-up,
discovery and the plant's fault.discovery_wait (3.5 s) each time. Here both are started once, managed
(autostart:=false, docs/lifecycle.md), and each run is: the run's parameters set on both nodes (they are inactive),
a recorder started for the run's bag, activate the controller, activate the plant; the plant runs num_samples samples
from sample 0 on a fresh model and goes back to inactive; the recorder stops once it holds every sample; deactivate
the controller. Each node re-reads its parameters at activate and starts from its initial state, with a fresh fault
writer, so each run's bag equals the bag of freshly started nodes (tests/graph/test_study_nodes_once.py).

Read-only parameters (sample_time, plant_model, executor, ...) cannot change on a running node: a run whose
read-only values differ from the running nodes' starts a new pair (the study's three sample times: three pairs).
The recorder is one process per run (one bag each). This module starts rclpy in the calling process (a hidden
client node for the parameter and lifecycle services).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from hdd_controller_pkg import parameters as controller_parameters
from hdd_plant_pkg import parameters as plant_parameters

from hdd_tools.engine.run_config import RunConfig, run_info
from hdd_tools.rostools.graph_runner import (EXIT_MEANING, Process, RunFailed, RunResult, check_bag, die_with_parent,
                                             executable, rate_from_log, recorder_args, round_trip_from_log)
from hdd_tools.rostools.processes import terminate

NODES = {"plant": "/hdd_plant", "controller": "/hdd_controller"}
READ_ONLY = {
    "plant": {s.name for s in (*plant_parameters.PARAMETERS, *plant_parameters.NODE_PARAMETERS) if s.read_only},
    "controller": {s.name for s in (*controller_parameters.PARAMETERS, *controller_parameters.NODE_PARAMETERS)
                   if s.read_only},
}
FIXED = {"wait_for_recorder", "autostart"}  # set on the command line of the managed processes
TRANSITIONS = {"configure": 1, "cleanup": 2, "activate": 3, "deactivate": 4}
SERVICE_TIMEOUT = 30.0  # s: a node's parameter or lifecycle service that does not answer within this long is a failure
RUN_END = "ended with exit code "  # the managed plant's line at the end of each run (plant_node._finish)


class _Client:
    """A hidden rclpy node in this process, spun in a thread, calling the nodes' parameter and lifecycle services."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"_hdd_study_{os.getpid()}", context=self.context,
                                      start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, name="managed-graph-client", daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:  # noqa: BLE001 - shut down under us
                if not self.context.ok():
                    return

    def _wait(self, future, what: str):
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(SERVICE_TIMEOUT) or future.result() is None:
            raise RunFailed(f"{what}: no answer within {SERVICE_TIMEOUT:g} s")
        return future.result()

    def _ready(self, client, what: str) -> None:
        deadline = time.monotonic() + SERVICE_TIMEOUT
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                raise RunFailed(f"{what}: service not available after {SERVICE_TIMEOUT:g} s")
            time.sleep(0.01)

    def transition(self, node: str, name: str) -> None:
        from lifecycle_msgs.srv import ChangeState

        client = self.node.create_client(ChangeState, f"{node}/change_state")
        try:
            self._ready(client, f"{node} {name}")
            request = ChangeState.Request()
            request.transition.id = TRANSITIONS[name]
            if not self._wait(client.call_async(request), f"{node} {name}").success:
                raise RunFailed(f"{node}: transition {name} refused (see its log)")
        finally:
            self.node.destroy_client(client)

    def state(self, node: str) -> str:
        from lifecycle_msgs.srv import GetState

        client = self.node.create_client(GetState, f"{node}/get_state")
        try:
            self._ready(client, f"{node} get_state")
            return self._wait(client.call_async(GetState.Request()), f"{node} get_state").current_state.label
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node: str, values: dict[str, object]) -> None:
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self.node, node)
        deadline = time.monotonic() + SERVICE_TIMEOUT
        while not client.services_are_ready():
            if time.monotonic() > deadline:
                raise RunFailed(f"{node}: parameter services not available")
            time.sleep(0.01)
        params = [Parameter(name, value=value) for name, value in values.items()]
        results = self._wait(client.set_parameters(params), f"{node} set_parameters").results
        refused = [f"{p.name}: {r.reason}" for p, r in zip(params, results) if not r.successful]
        if refused:
            raise RunFailed(f"{node} refused parameters: {'; '.join(refused)}")

    def close(self) -> None:
        import rclpy

        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


class ManagedGraph:
    """Context manager: one managed plant and controller (restarted only for other read-only values) for many runs."""

    def __init__(self, work_dir: Path, env: dict[str, str] | None = None, timeout: float = 600.0) -> None:
        self.work_dir, self.timeout = Path(work_dir), timeout
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.env["PYTHONUNBUFFERED"] = "1"
        self.processes: dict[str, Process] = {}
        self.fixed: dict[str, dict[str, object]] = {}  # the running nodes' read-only values
        self.client: _Client | None = None
        self.pairs = 0  # plant/controller pairs started

    def __enter__(self) -> ManagedGraph:
        self.client = _Client()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stop_nodes()
        if self.client is not None:
            self.client.close()
            self.client = None

    # --- the node processes
    def _start(self, name: str, cmd: list[str], log: Path) -> Process:
        log.parent.mkdir(parents=True, exist_ok=True)
        with open(log, "wb") as out:
            popen = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=self.env, start_new_session=True,
                                     stdin=subprocess.DEVNULL, preexec_fn=die_with_parent(os.getpid()))
        return Process(name, popen, log)

    @staticmethod
    def _stop(proc: Process, grace: float = 10.0) -> int:
        return terminate(proc.popen, grace)

    def _stop_nodes(self) -> None:
        for name in ("plant", "controller"):
            proc = self.processes.pop(name, None)
            if proc is not None:
                self._stop(proc)
        self.fixed = {}

    def _read_only_values(self, cfg: RunConfig) -> dict[str, dict[str, object]]:
        return {"plant": {n: cfg.plant[n] for n in sorted(READ_ONLY["plant"] - FIXED)},
                "controller": {n: cfg.controller[n] for n in sorted(READ_ONLY["controller"] - FIXED)}}

    def _ensure_nodes(self, cfg: RunConfig, params: Path) -> None:
        fixed = self._read_only_values(cfg)
        if fixed == self.fixed and all(p.popen.poll() is None for p in self.processes.values()):
            return
        self._stop_nodes()
        self.pairs += 1
        logs = self.work_dir / "logs"
        managed = ["-p", "autostart:=false", "-p", "wait_for_recorder:=true"]
        self.processes["controller"] = self._start(
            "controller", [executable("hdd_controller_pkg", "controller"), "--ros-args", "--params-file", str(params),
                           *managed], logs / f"controller.{self.pairs}.log")
        self.processes["plant"] = self._start(
            "plant", [executable("hdd_plant_pkg", "plant"), "--ros-args", "--params-file", str(params), *managed],
            logs / f"plant.{self.pairs}.log")
        assert self.client is not None
        for name in ("controller", "plant"):
            self.client.transition(NODES[name], "configure")
        self.fixed = fixed

    def _settable(self, name: str, values: dict[str, object]) -> dict[str, object]:
        return {k: v for k, v in values.items() if k not in READ_ONLY[name] and k not in FIXED}

    # --- one run
    def run(self, cfg: RunConfig, run_dir: Path) -> RunResult:
        """Run ``cfg`` with its bag in ``run_dir/bag``, as graph_runner.GraphRun(record=True) does."""
        run_dir = Path(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        params = run_dir / "params.yaml"
        params.write_text(cfg.params_yaml())
        info = run_dir / "run_info.json"
        info.write_text(json.dumps(run_info(cfg, mode="node_graph"), indent=1, sort_keys=True))
        t0 = time.monotonic()
        self._ensure_nodes(cfg, params)
        assert self.client is not None
        self.client.set_parameters(NODES["controller"], self._settable("controller", cfg.controller))
        self.client.set_parameters(NODES["plant"], self._settable("plant", cfg.plant))
        plant = self.processes["plant"]
        log_start = plant.log.stat().st_size  # this run's lines come after
        bag = run_dir / "bag"
        recorder = self._start("recorder", [sys.executable, "-m", "hdd_tools.standins.recorder_node",
                                            *recorder_args(bag, info, cfg.num_samples)], run_dir / "logs" / "recorder.log")
        try:
            self.client.transition(NODES["controller"], "activate")
            self.client.transition(NODES["plant"], "activate")
            deadline = t0 + self.timeout
            code = None
            while code is None:
                for proc in (plant, self.processes["controller"], recorder):
                    if proc.popen.poll() is not None and not (proc is recorder and proc.popen.returncode == 0):
                        raise RunFailed(f"{proc.name} exited early with code {proc.popen.returncode}: "
                                        f"{proc.last_lines()}", {proc.name: proc.popen.returncode}, bag)
                code = _run_end_code(plant.log, log_start)
                if time.monotonic() > deadline:
                    raise RunFailed(f"run timed out after {self.timeout:g} s: {plant.last_lines()}", {}, bag)
                time.sleep(0.02)
            wall = time.monotonic() - t0
            run_log = run_dir / "logs" / "plant.log"
            run_log.write_bytes(plant.log.read_bytes()[log_start:])
            samples = _samples(run_log)
            codes = {"plant": code}
            if samples == cfg.num_samples and code == 0:
                try:
                    codes["recorder"] = recorder.popen.wait(max(deadline - time.monotonic(), 5.0))
                except subprocess.TimeoutExpired:
                    pass
            codes.setdefault("recorder", self._stop(recorder))
        finally:
            if recorder.popen.poll() is None:
                self._stop(recorder)
            if self.processes.get("controller") is not None and self.processes["controller"].popen.poll() is None:
                if self.client.state(NODES["controller"]) == "active":
                    self.client.transition(NODES["controller"], "deactivate")
        failed = {name: c for name, c in codes.items() if c != 0}
        if failed:
            name = "plant" if "plant" in failed else next(iter(failed))
            meaning = f" ({EXIT_MEANING[failed[name]]})" if name == "plant" and failed[name] in EXIT_MEANING else ""
            raise RunFailed(f"{name} ended with code {failed[name]}{meaning}", codes, bag)
        check_bag(bag, samples)
        return RunResult(cfg, run_dir, bag, wall, rate_from_log(run_log), codes, 0, round_trip_from_log(run_log))


def _run_end_code(log: Path, start: int) -> int | None:
    """The exit code of the run that began at byte ``start`` of the plant's log, once it has ended (else None)."""
    text = log.read_bytes()[start:].decode(errors="replace")
    if RUN_END not in text:
        return None
    return int(text.rsplit(RUN_END, 1)[1].split(";")[0].strip())


def _samples(log: Path) -> int:
    for line in reversed(log.read_text(errors="replace").splitlines()):
        if "run complete: " in line:
            return int(line.split("run complete: ")[1].split(" samples")[0])
    return -1
