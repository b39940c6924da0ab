"""The Seek action (hdd_interfaces/action/Seek), served for the controller node (docs/seek.md).

The action server lives on a companion node, ``_hdd_seek``, spun by its own multi-threaded executor in a thread of
the controller's process: rclpy 7.1.6's EventsExecutor (the loop's default) never answers action goal requests,
and the action's blocking execute callbacks must not hold up the lock-step loop. The two threads
meet in :class:`SeekActionServer`: the action thread queues goals and cancels; the loop thread applies them at the
start of a sample, steps the servo (seek_servo.py) and posts feedback and results. So a goal acts at a sample
boundary, and a goal or cancel never blocks or changes a sample already under way.

A new goal preempts the running one (which ends aborted, "preempted"); a cancel retargets the servo to the track
nearest to the head and ends the goal canceled; a goal beyond the stroke (seek.max_track) is rejected and the
reason logged. Once a seek has settled (or timed out) its follower becomes the node's controller, with the
reference parameters set to the held track.
"""
from __future__ import annotations

import threading

import rclpy
from hdd_interfaces.action import Seek
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from hdd_controller_pkg.controllers import ControlOutput
from hdd_controller_pkg.seek import MODES
from hdd_controller_pkg.seek_baseline import BASELINE
from hdd_controller_pkg.seek_servo import SeekReport, SeekServo, goal_reason

SEEK_ACTION = "/hdd/seek"
FEEDBACK_PERIOD = 0.02  # s (wall): how often a goal's feedback is published


class SeekActionServer:
    """The Seek action of a controller node: ``update(k, y)`` is the node's per-sample hook."""

    def __init__(self, controller: Node) -> None:
        self.controller = controller
        self.lock = threading.Lock()
        self.requests: list[tuple[str, bytes, float]] = []
        self.goal: bytes | None = None
        self.servo: SeekServo | None = None
        self.feedback: dict[bytes, tuple[int, str, float, float]] = {}
        self.finished: dict[bytes, tuple[str, SeekReport, str]] = {}
        # No parameter services: its parameters are the controller's (`ros2 param` lists only the controller).
        # Hidden (leading '_', as ROS names internal nodes): `ros2 node list` and the live view's parameter panel
        # show the loop's nodes only, as before the server was on by default.
        self.node = rclpy.create_node("_hdd_seek", context=controller.context, start_parameter_services=False)
        self.server = ActionServer(self.node, Seek, SEEK_ACTION, execute_callback=self._execute,
                                   goal_callback=self._on_goal, cancel_callback=lambda _: CancelResponse.ACCEPT,
                                   callback_group=ReentrantCallbackGroup())
        self.executor = MultiThreadedExecutor(num_threads=4, context=controller.context)
        self.executor.add_node(self.node)
        self.stopping = False
        self.thread = threading.Thread(target=self._spin, name="hdd_seek", daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        # spin_once with a stop flag, not spin(): close() then joins a thread that is not inside a wait.
        try:
            while not self.stopping and self.controller.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception:  # noqa: BLE001 - the context shut down under us: the process is ending
            pass

    def close(self) -> None:
        self.stopping = True
        self.thread.join(timeout=5.0)
        self.server.destroy()
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()

    # --- action thread ---------------------------------------------------------------------------------------
    def _target(self, goal: Seek.Goal) -> float:
        pitch = float(self.controller.values["seek.track_pitch"])
        return float(goal.target_position) if goal.use_position else goal.target_track * pitch

    def _on_goal(self, goal: Seek.Goal) -> GoalResponse:
        values = self.controller.values
        reason = goal_reason(values, self._target(goal))
        if values["controller_type"] == BASELINE:
            # After a goal the follower becomes the node's law, and a runtime parameter change rebuilds that law
            # as a SampledController: the baseline's in-process follower (seek_baseline.py) cannot be taken over
            # that way yet, so its seeks run in the seek study only.
            reason = ("the Seek action hands over to pd, rise_nn or pid; benchmark_baseline follows seeks in the "
                      "seek study only (python -m hdd_tools.experiments.seek_study)")
        if reason is not None:
            self.controller.get_logger().warning(f"seek goal refused: {reason}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _execute(self, handle) -> Seek.Result:
        gid = bytes(handle.goal_id.uuid)
        target = self._target(handle.request)
        self.controller.get_logger().info(f"seek goal accepted: target {target:g} m")
        with self.lock:
            self.requests.append(("goal", gid, target))
        cancel_sent = False
        event = threading.Event()
        while True:
            event.wait(FEEDBACK_PERIOD)
            with self.lock:
                done = self.finished.pop(gid, None)
                fb = self.feedback.pop(gid, None)
                if handle.is_cancel_requested and not cancel_sent:
                    self.requests.append(("cancel", gid, 0.0))
                    cancel_sent = True
            if done is not None:
                return self._finish(handle, *done)
            if fb is not None and handle.is_active:
                msg = Seek.Feedback()
                msg.sample, msg.mode, msg.track_error, msg.velocity = fb
                handle.publish_feedback(msg)
            if not self.controller.context.ok():
                handle.abort()
                return Seek.Result(message="controller shutting down")

    def _finish(self, handle, status: str, report: SeekReport, message: str) -> Seek.Result:
        result = Seek.Result(message=message, **vars(report))
        {"succeeded": handle.succeed, "canceled": handle.canceled, "aborted": handle.abort}[status]()
        self.controller.get_logger().info(f"seek goal {status}: {message}")
        return result

    # --- loop thread -----------------------------------------------------------------------------------------
    def update(self, k: int, y: float) -> ControlOutput | None:
        """The command of sample k while a seek runs (None: the node's controller answers)."""
        if self.servo is None and not self.requests:
            # No seek and none asked for: answer without the lock, which costs ~2 us a sample on the loop's path.
            # servo is only set here, in the loop's thread; a goal appended meanwhile is taken at the next sample.
            return None
        with self.lock:
            for kind, gid, target in self.requests:
                self._apply(kind, gid, target)
            self.requests.clear()
            servo = self.servo
            if servo is None:
                return None
            out = servo.update(k, y)
            if self.goal is not None:
                self.feedback[self.goal] = (k, MODES[servo.mode], servo.track_error, servo.velocity)
                if servo.settled or servo.timed_out:
                    message = "settled" if servo.settled else "not settled within seek.timeout"
                    self._end(self.goal, "succeeded" if servo.settled else "aborted", message)
            if self.goal is None and servo.follower is not None:
                self._hand_over(servo)
            return out

    def _apply(self, kind: str, gid: bytes, target: float) -> None:
        node = self.controller
        if kind == "goal":
            if self.goal is not None:
                self._end(self.goal, "aborted", "preempted by a newer goal")
            if self.servo is None:
                ctrl = node.controller
                self.servo = SeekServo(node.values, target, ctrl.state, ctrl.last_output)
            else:
                self.servo.retarget(target)
            self.goal = gid
        elif kind == "cancel" and gid == self.goal and self.servo is not None:
            pitch = self.servo.pitch
            last = self.servo.last_output
            y = last.y if last is not None else self.servo.target
            report = self.servo.report()
            hold = round(y / pitch) * pitch
            self.servo.retarget(hold)
            report.target_position = hold
            self.finished[gid] = ("canceled", report, f"canceled: holding track {round(y / pitch)}")
            self.goal = None

    def _end(self, gid: bytes, status: str, message: str) -> None:
        assert self.servo is not None
        self.finished[gid] = (status, self.servo.report(), message)
        self.goal = None

    def _hand_over(self, servo: SeekServo) -> None:
        """The follower becomes the node's controller; its reference parameters say which track it holds."""
        node = self.controller
        node.controller = servo.follower
        self.servo = None
        node.set_parameters([Parameter("reference.type", value="step"),
                             Parameter("reference.target", value=float(servo.target)),
                             Parameter("reference.step_time", value=0.0)])
