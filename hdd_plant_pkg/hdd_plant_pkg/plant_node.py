"""Plant node: owns simulated time and steps the VCM model in lock-step with the controller.

Per sample k: publish /clock = t_k, the plant state and the measurement y_k; wait for the command answering
sample k; advance the model over [t_k, t_k+1) with it held; repeat until `num_samples` measurements are
answered, then exit 0. The equations live in plant.py; this file only moves messages.
"""
from __future__ import annotations

import sys
import time

from hdd_common import ros_params, topics
from hdd_common.ros_runtime import StartupError, run_node
from hdd_common.sim_time import stamp_at
from hdd_interfaces.msg import Measurement, PlantState, VcmCommand
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from hdd_plant_pkg import parameters
from hdd_plant_pkg.plant import PlantSample, make_plant, retuned

class PlantNode(Node):
    def __init__(self) -> None:
        super().__init__("hdd_plant")
        self.done = Future()
        physics = ros_params.declare(self, parameters.PARAMETERS)
        plumbing = ros_params.declare(self, parameters.NODE_PARAMETERS)
        unknown = ros_params.undeclared_overrides(self)
        if unknown:
            raise StartupError(f"unknown parameter(s) {', '.join(unknown)}; see `ros2 param list /hdd_plant`")
        reasons = parameters.validate_values(physics)
        if reasons:
            raise StartupError("; ".join(reasons))
        self.values = physics
        self.executor_kind = str(plumbing["executor"])
        self.command_timeout = float(plumbing["command_timeout"])
        self.startup_timeout = float(plumbing["startup_timeout"])
        self.wait_for_recorder = bool(plumbing["wait_for_recorder"])
        self.plant = make_plant(physics)
        self.sample_time = float(physics["sample_time"])
        self.num_samples = int(physics["num_samples"])

        qos = QoSProfile(depth=topics.LOCKSTEP_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK, qos)
        self.pub_state = self.create_publisher(PlantState, topics.PLANT_STATE, qos)
        self.pub_meas = self.create_publisher(Measurement, topics.MEASUREMENT, qos)
        self.sub_cmd = self.create_subscription(VcmCommand, topics.COMMAND, self._on_command, qos)
        # Messages are reused every sample: no per-sample allocation beyond what rclpy does.
        self.msg_clock, self.msg_state, self.msg_meas = Clock(), PlantState(), Measurement()
        self.msg_meas.sample_time = self.sample_time

        self.k = 0  # sample whose command we wait for
        self.ignored = 0  # stale, duplicated or out-of-order commands
        self.started = False
        self.t_wait = time.monotonic()
        self.t_run0 = 0.0
        self.watchdog = self.create_timer(0.05, self._watchdog)
        # Runtime changes: validated when set, applied once between advancing sample k and measuring k+1.
        self.pending: dict[str, object] = {}
        ros_params.change_validator(self, (*parameters.PARAMETERS, *parameters.NODE_PARAMETERS),
                                    parameters.validate_values, self.values, {**self.values, **plumbing},
                                    self.pending)

    # --- start-up: wait until every peer is matched, because a reliable message sent before matching is lost
    def _peers_ready(self) -> bool:
        rec = 1 if self.wait_for_recorder else 0
        return (self.pub_meas.get_subscription_count() >= 1 + rec
                and self.sub_cmd.get_publisher_count() >= 1
                and self.pub_state.get_subscription_count() >= rec
                and self.pub_clock.get_subscription_count() >= rec)

    def _watchdog(self) -> None:
        now = time.monotonic()
        if not self.started:
            if self._peers_ready():
                self.started = True
                self.get_logger().info(
                    f"starting {self.num_samples} samples at Te = {self.sample_time:g} s")
                self.t_run0 = self.t_wait = now
                self._publish(self.plant.measure(0))
            elif now - self.t_wait > self.startup_timeout:
                self._finish(3, f"no controller on {topics.COMMAND} after {self.startup_timeout:g} s"
                             + (" (or no recorder)" if self.wait_for_recorder else ""))
            return
        if now - self.t_wait > self.command_timeout:
            self._finish(3, f"no command for sample {self.k} within command_timeout = {self.command_timeout:g} s")

    def _publish(self, s: PlantSample) -> None:
        sec, nanosec = stamp_at(s.sample, self.sample_time)
        for msg in (self.msg_clock.clock, self.msg_state.stamp, self.msg_meas.stamp):
            msg.sec, msg.nanosec = sec, nanosec
        self.pub_clock.publish(self.msg_clock)
        st = self.msg_state
        st.sample, st.q, st.q_dot, st.z, st.friction = s.sample, s.q, s.q_dot, s.z, s.friction
        st.w_in, st.w_out, st.noise, st.u_applied = s.w_in, s.w_out, s.noise, s.u_applied
        self.pub_state.publish(st)
        self.msg_meas.sample, self.msg_meas.y = s.sample, s.y
        self.pub_meas.publish(self.msg_meas)

    def _on_command(self, msg: VcmCommand) -> None:
        if not self.started or msg.sample != self.k or self.done.done():
            self.ignored += 1  # never applied twice, never applied early
            return
        if msg.sample_time != self.sample_time:
            self._finish(2, f"sample_time mismatch: plant {self.sample_time:g} s, controller {msg.sample_time:g} s;"
                         " give both nodes the same sample_time")
            return
        self.plant.advance(msg.u)
        self.k += 1
        if self.pending:
            self._apply_pending()
        self.t_wait = time.monotonic()
        if self.k >= self.num_samples:
            rate = self.k / max(self.t_wait - self.t_run0, 1e-9)
            self._finish(0, f"run complete: {self.k} samples, {rate:.0f} samples/s, {self.ignored} commands ignored")
            return
        self._publish(self.plant.measure(self.k))

    def _apply_pending(self) -> None:
        changes = dict(self.pending)
        self.pending.clear()
        for name in ("command_timeout", "startup_timeout"):
            if name in changes:
                setattr(self, name, float(changes.pop(name)))
        if changes:
            self.values.update(changes)
            self.plant = retuned(self.plant, self.values)
            self.num_samples = int(self.values["num_samples"])
        self.get_logger().info(f"sample {self.k}: applied " + ", ".join(f"{n}={v!r}" for n, v in changes.items()))

    def _finish(self, code: int, text: str) -> None:
        if self.done.done():
            return
        (self.get_logger().info if code == 0 else self.get_logger().error)(text)
        self.watchdog.cancel()
        self.done.set_result(code)


def main(args: list[str] | None = None) -> int:
    return run_node("hdd_plant", PlantNode, args)


if __name__ == "__main__":
    sys.exit(main())
