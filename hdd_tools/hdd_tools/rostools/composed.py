"""Composed mode: plant, controller and (optionally) recorder nodes in ONE process on one executor.

The executor is rclpy's SingleThreadedExecutor by default. The EventsExecutor is ~10 % faster here, but with the
intra-process pump running it left a parameter request unanswered until the next request arrived (3 runs in 5 of
tests/graph/test_composed.py: `ros2 param set` timed out and its change was applied 10 s late); the
SingleThreadedExecutor answered every request within 0.25 s. ``executor_kind="events"`` still selects it.

The same node classes as the multi-process graph, each with its own parameters (``parameter_overrides`` built from
the RunConfig, ``use_global_arguments=False`` so no node sees another's command line), on a private rclpy context.
By default the loop topics travel intra-process (hdd_common.ros.loop_transport.IntraProcessBus, rclpy's counterpart of
rclcpp's use_intra_process_comms): the bytes go from publisher to in-process subscribers without the middleware,
and on DDS too whenever something outside the process subscribes. Parameters, services, /parameter_events,
/rosout and /hdd/fault stay on DDS. ``intra_process=False`` sends the loop topics through the middleware as well
(the bare one-process ping-pong limit applies then).

Start-up order matters with one executor: the controller blocks in its first callback until the recorder has
subscribed to its topics, so the recorder is created first and the plant only once the recorder holds the
controller's topics; the plant then waits (in its watchdog timer) until the recorder has its own topics too.

    from hdd_tools.rostools.composed import run_composed
    result = run_composed(build_run_config("step", "pd"), Path("output/runs/composed"))
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from hdd_common import topics
from hdd_tools.rostools.graph_runner import RunFailed, RunResult, check_bag, recorder_args
from hdd_tools.engine.run_config import RunConfig, run_info


def _overrides(values: dict[str, object]) -> list:
    from rclpy.parameter import Parameter

    return [Parameter(name, value=value) for name, value in values.items()]


def run_composed(cfg: RunConfig, run_dir: Path, record: bool = True, timeout: float = 300.0,
                 executor_kind: str = "single_threaded", intra_process: bool = True, quiet: bool = False) -> RunResult:
    """Run one config with all nodes in this process; the bag (when recording) is ``run_dir/bag``.

    Raises RunFailed (like run_graph) when a node fails to start, the plant stops with a non-zero code, the
    run times out, or the bag does not hold one message per sample on every loop topic."""
    import rclpy
    from hdd_common.ros.loop_transport import IntraProcessBus
    import rclpy.logging
    from rclpy.logging import LoggingSeverity
    from hdd_common.ros.ros_runtime import StartupError
    from hdd_controller_pkg.controller_node import ControllerNode
    from hdd_plant_pkg.plant_node import PlantNode
    from hdd_tools.standins.recorder_node import RecorderNode, parse_args

    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "params.yaml").write_text(cfg.params_yaml())
    info = run_dir / "run_info.json"
    info.write_text(json.dumps(run_info(cfg, mode="composed"), indent=1, sort_keys=True))
    bag = run_dir / "bag" if record else None
    plant_values = dict(cfg.plant)
    ctrl_values = dict(cfg.controller)
    plant_values["wait_for_recorder"] = record
    ctrl_values["wait_for_recorder"] = record
    plant_values["executor"] = ctrl_values["executor"] = executor_kind

    for name in ("rosbag2_recorder", "hdd_controller", "hdd_plant"):
        # quiet: warnings and errors only (the study runs 16 of these; the multi-process graph logs to files)
        rclpy.logging.set_logger_level(name, LoggingSeverity.WARN if quiet else LoggingSeverity.INFO)
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    common = {"context": context, "use_global_arguments": False}
    bus = IntraProcessBus() if intra_process else None
    nodes: list = []
    recorder = controller = plant = None
    executor = None
    t0 = time.monotonic()
    deadline = t0 + timeout
    try:
        if executor_kind == "events":
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor(context=context)
        else:
            from rclpy.executors import SingleThreadedExecutor

            executor = SingleThreadedExecutor(context=context)
        try:
            if record:
                recorder = RecorderNode(parse_args(recorder_args(bag, info, cfg.num_samples)), bus=bus, **common)  # type: ignore[arg-type]
                nodes.append(recorder)
                executor.add_node(recorder)
            controller = ControllerNode(None, bus=bus, parameter_overrides=_overrides(ctrl_values), **common)
            nodes.append(controller)
            executor.add_node(controller)
            if recorder is not None:
                wanted = (topics.COMMAND, topics.CONTROLLER_STATE)
                while not all(recorder.subscriptions_by_topic.get(t) for t in wanted):
                    if time.monotonic() > deadline:
                        raise RunFailed("composed: the recorder never subscribed to the controller's topics")
                    executor.spin_once(timeout_sec=0.02)
            plant = PlantNode(bus=bus, parameter_overrides=_overrides(plant_values), **common)
            nodes.append(plant)

            executor.add_node(plant)
        except StartupError as exc:
            raise RunFailed(f"composed: a node failed to start: {exc}") from None
        while not plant.done.done():
            if time.monotonic() > deadline:
                raise RunFailed(f"composed: run timed out after {timeout:g} s at sample {plant.k}")
            if controller.done.done():
                raise RunFailed(f"composed: controller stopped with code {controller.done.result()}")
            if recorder is not None and recorder.done.done():
                # The recorder stops early only on a fault of its own (a full disk): a run it no longer records
                # is stopped rather than run to its end.
                raise RunFailed(f"composed: recorder stopped with code {recorder.done.result()} at sample {plant.k}")
            # Always with a timeout: rclpy 7.1's EventsExecutor never fires timers when spun without one.
            executor.spin_until_future_complete(plant.done, timeout_sec=1.0)
        code = int(plant.done.result())
        samples = int(plant.k)
        rate = samples / max(plant.t_wait - plant.t_run0, 1e-9)
        round_trip = plant.round_trip_percentiles()
        if code != 0:
            raise RunFailed(f"composed: plant stopped with code {code} at sample {samples}")
        if recorder is not None:
            # The recorder stops by itself once it holds every sample of every loop topic (of the samples run:
            # a run can be ended early by a num_samples change).
            recorder.expect(samples)
            grace = time.monotonic() + max(deadline - time.monotonic(), 5.0)
            while not recorder.done.done() and time.monotonic() < grace:
                executor.spin_until_future_complete(recorder.done, timeout_sec=0.5)
            # It counts the loop topics only: let /clock (its own reader queue) drain too, until quiet.
            last, quiet_since = recorder.count, time.monotonic()
            while time.monotonic() - quiet_since < 0.2 and time.monotonic() < grace:
                executor.spin_once(timeout_sec=0.05)
                if recorder.count != last:
                    last, quiet_since = recorder.count, time.monotonic()
        wall = time.monotonic() - t0
    finally:
        for node in reversed(nodes):
            close = getattr(node, "close", None)
            if close is not None:
                try:
                    close()
                except Exception:  # noqa: BLE001 - finalising the bag must not hide the first error
                    pass
        if executor is not None:
            for node in nodes:
                executor.remove_node(node)
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        context.try_shutdown()
    if bag is not None:
        check_bag(bag, samples)
    return RunResult(cfg, run_dir, bag, wall, rate, {"composed": code}, round_trip_us=round_trip)
