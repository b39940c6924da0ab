"""Controller node: answers each measurement y_k with the saturated VCM command u_k.

`controller_type` selects the law (rise_nn or pd); the console scripts `rise_nn` and `pd` preset it. The laws
live in controllers.py (RISE in rise.py, NN in nn.py, PD in pd.py); this file only moves messages, as CDR bytes
(hdd_common.ros.wire) over raw DDS or, in composed mode, the intra-process bus (hdd_common.ros.loop_transport).
What to do with each measurement and each plant run is decided without ROS (measurement_supervisor.py).
"""
from __future__ import annotations

import math
import sys
import time

from hdd_common import topics
from hdd_common.commander_guard import Verdict
from hdd_common.display import DisplayGate
from hdd_common.loop_supervision import (EXIT_FAULT_STOP, EXIT_USAGE, REFUSE, STOP, applied_text, trusted_again,
                                         untrusted_action)
from hdd_common.ros import ros_params, wire
from hdd_common.ros.fault_reporter import FaultReporter, drain
from hdd_common.ros.loop_transport import IntraProcessBus, LoopPublisher, create_loop_subscription
from hdd_common.ros.managed_node import ManagedLoopNode, destroy_loop_entities
from hdd_common.ros.recorder_match import recorder_reads
from hdd_common.ros.ros_runtime import StartupError, run_node
from hdd_common.ros.trusted_topic import TrustedTopic
from hdd_interfaces.msg import ControllerState, Measurement, VcmCommand
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy

from hdd_controller_pkg import parameters
from hdd_controller_pkg.controllers import ControlOutput, make_controller, retuned
from hdd_controller_pkg.measurement_supervisor import (GAP, IN_ORDER, NEW_RUN, PLANT_GONE_TIMEOUT, STALE,
                                                       MeasurementSupervisor)
from hdd_controller_pkg.seek_action import SeekActionServer
from hdd_controller_pkg.usage import usage


class ControllerNode(ManagedLoopNode):
    """Managed node (hdd_common.ros.managed_node): configure makes the law and the loop topics, activate answers
    measurements. It outlives plant runs: each new plant's run starts the law from its initial state."""

    def __init__(self, controller_type: str | None = None, bus: IntraProcessBus | None = None,
                 **node_kwargs) -> None:
        super().__init__("hdd_controller", **node_kwargs)
        self.bus = bus
        self.plant_bus_fed = bus is not None  # composed: measurements come over the bus, outsiders cannot reach us
        self.preset = {"controller_type": controller_type} if controller_type else None
        law, plumbing = ros_params.declare_checked(self, parameters.PARAMETERS, parameters.NODE_PARAMETERS,
                                                   parameters.validate_values, self.preset)
        self.values = law
        self.executor_kind = str(plumbing["executor"])
        self.faults = FaultReporter(self, "hdd_controller")
        self.pub_fault = self.faults  # what recorder_match and the drain look at
        self.active = False
        self.configured = False
        self.seek = None
        self.pub_cmd = self.pub_state = self.sub_meas = self.plant_watch = self.plants = None
        self.sup = MeasurementSupervisor()  # the plant run under way (a fresh one per run)
        self.last_run: tuple[int, int, int] | None = None  # (next sample, ignored, refused) of the last plant run
        # Runtime changes: validated when set, applied once at the start of the next sample.
        self.pending: dict[str, object] = {}
        ros_params.change_validator(self, (*parameters.PARAMETERS, *parameters.NODE_PARAMETERS),
                                    parameters.validate_values, self.values, self.values, self.pending)
        self.start(bool(plumbing["autostart"]))

    # --- lifecycle (hdd_common.ros.managed_node)
    def configure_loop(self) -> None:
        """Read and validate the parameters in effect, make the law and the loop topics."""
        plumbing = self._read_parameters()
        make_controller(self.values).update(0, 0.0)  # a throwaway law: load the compiled kernels now, not in sample 0
        if not self.configured:
            self._create_loop_topics(plumbing)
        self.configured = True
        self._new_plant_run()
        self.get_logger().info(f"{self.values['controller_type']} controller configured, Te = {self.sample_time:g} s")

    def _read_parameters(self) -> dict[str, object]:
        """The parameters in effect (those set since the last read included), validated; returns the plumbing."""
        law, plumbing = ros_params.read_checked(self, parameters.PARAMETERS, parameters.NODE_PARAMETERS,
                                                parameters.validate_values)
        self.pending.clear()
        self.values.clear()
        self.values.update(law)
        self.wait_for_recorder = bool(plumbing["wait_for_recorder"])
        self.plant_action = str(plumbing["fault.plant_action"])
        self.sample_time = float(law["sample_time"])
        if self.configured:
            self.display.set_rate(float(plumbing["display_rate"]))
        return plumbing

    def _create_loop_topics(self, plumbing: dict[str, object]) -> None:
        bus = self.bus
        # The Seek action (seek_action.py), on unless seek_action:=false: it drives the law while a seek runs.
        # Made before the loop's topics: a plant starts once it matches them, and the server's set-up (its node,
        # executor and thread) would otherwise delay this node's first answer (seen: a controller killed right
        # after the plant's start had not answered sample 0 yet).
        self.seek = SeekActionServer(self) if plumbing["seek_action"] else None
        qos = QoSProfile(depth=topics.LOCKSTEP_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.display = DisplayGate(float(plumbing["display_rate"]))  # the display mirrors (hdd_common.display)
        self.pub_cmd = LoopPublisher(self, VcmCommand, topics.COMMAND, qos, bus, lock_step=True, display=self.display)
        self.pub_state = LoopPublisher(self, ControllerState, topics.CONTROLLER_STATE, qos, bus, display=self.display)
        self.sub_meas = create_loop_subscription(self, Measurement, topics.MEASUREMENT, self._on_measurement, qos,
                                                 bus)
        # Who sends measurements (docs/security.md): one trusted publisher of /hdd/measurement per plant run.
        self.plants = TrustedTopic(self, topics.MEASUREMENT, self.sub_meas, self.plant_bus_fed)
        self.plant_watch = self.create_timer(0.1, self._watch_plant)

    def activate_loop(self) -> None:
        """Answer measurements from now on, with the parameters in effect now (set while inactive included): the
        first plant run is answered as by a controller started with them."""
        self._read_parameters()
        self._new_plant_run()
        self.active = True
        self.get_logger().info(f"{self.values['controller_type']} controller ready, Te = {self.sample_time:g} s")

    def deactivate_loop(self) -> None:
        self.active = False
        self.faults.renew()  # the next run's bag holds the next run's events only
        self._new_plant_run()  # an activation later answers its first measurement with the law's initial state

    def cleanup_loop(self) -> None:
        if self.seek is not None:
            self.seek.close()
            self.seek = None
        if self.plant_watch is not None:
            self.destroy_timer(self.plant_watch)
        if self.bus is None:
            destroy_loop_entities(self, self.pub_cmd, self.pub_state, self.sub_meas)
        self.pub_cmd = self.pub_state = self.sub_meas = self.plant_watch = None
        self.configured = False

    def _new_plant_run(self) -> None:
        """The state a freshly started controller has before its first measurement: the law at its initial state,
        no plant trusted yet, nothing held, nothing counted (each plant run is answered as by a new process)."""
        self.controller = make_controller(self.values)
        self.sup = MeasurementSupervisor()
        if self.plants is not None:
            self.plants.release()

    def _wait_for_recorder(self, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        # The recorder itself, not just any reader (recorder_match's docstring).
        while not (self.pub_cmd.get_subscription_count() >= 2
                   and recorder_reads(self, self.pub_cmd, topics.COMMAND)
                   and recorder_reads(self, self.pub_state, topics.CONTROLLER_STATE)):
            if time.monotonic() > deadline:
                raise StartupError("no recorder subscribed to the command and controller-state topics")
            time.sleep(0.005)  # matching happens in the middleware's threads, not in this executor

    # --- the loop
    def _on_measurement(self, data: bytes) -> None:
        if not self.active:
            return  # inactive (a manager deactivated us): no answer, the plant's command_timeout decides
        try:
            sec, nanosec, k, sample_time, y = wire.decode_or_fallback(data, wire.decode_measurement, Measurement)
        except ValueError as exc:
            self.sup.ignored += 1
            self.get_logger().warning(f"unreadable measurement ignored: {exc}", throttle_duration_sec=1.0)
            return
        stamp = (sec, nanosec)
        if not self._measurement_trusted(k, stamp):
            return
        if sample_time != self.sample_time:
            self._sample_time_mismatch(sec, nanosec, k, sample_time)
            return
        sup = self.sup
        order = sup.order(k)
        if order is not IN_ORDER:
            if order is STALE:
                return
            if order is NEW_RUN:  # answered as a freshly started controller would
                self._new_plant_run()
                sup = self.sup
                sup.fault_k, sup.fault_stamp = k, stamp
            elif order is GAP:
                self._fault(k, stamp, "measurement_gap", "restart", sup.restart_at(k))
                self.controller = make_controller(self.values)
        if not math.isfinite(y):
            held_y, action, detail = sup.refuse(y)
            if held_y is None:  # nothing to hold yet: answer zero, start at the next good measurement
                self.pub_cmd.publish(wire.encode_vcm_command(sec, nanosec, k, self.sample_time, 0.0, 0.0, False))
                self._fault(k, stamp, "bad_measurement", action, detail)
                return
            self._fault(k, stamp, "bad_measurement", action, detail)
            y = held_y
        if sup.next_k is None and self.wait_for_recorder:
            self._wait_for_recorder()
        if self.pending:
            self._apply_pending(k)
        self.display.tick()
        state_wanted = self.pub_state.wanted()
        out = self.seek.update(k, y) if self.seek else None
        if out is None:
            u, u_raw, saturated, u_inputs = self.controller.update(k, y)
            if state_wanted:  # the whole output only for a reader
                out = self.controller.last_output
        else:
            u, u_raw, saturated, u_inputs = out.u, out.u_raw, out.saturated, out.u_inputs
        sup.answered(k, y)
        self._publish(sec, nanosec, k, u, u_raw, saturated, u_inputs, out if state_wanted else None)

    def _sample_time_mismatch(self, sec: int, nanosec: int, k: int, sample_time: float) -> None:
        self.get_logger().error(f"sample_time mismatch: controller {self.sample_time:g} s, plant {sample_time:g} s; "
                                "give both nodes the same sample_time")
        if not self.done.done():
            # One command carrying our sample time, so that the plant refuses the pair too.
            self.pub_cmd.publish(wire.encode_vcm_command(sec, nanosec, k, self.sample_time, 0.0, 0.0, False))
            # Exiting at once could take the unsent command with us: the plant would never learn why.
            self.pub_cmd.wait_for_all_acked(Duration(seconds=5.0))
            self.done.set_result(EXIT_USAGE)

    def _fault(self, k: int, stamp: tuple[int, int] | None, kind: str, action: str, detail: str,
               publishers: list[str] | None = None) -> None:
        self.faults.report(k, stamp, kind, action, detail, self.sup.ignored, self.sup.refused, publishers)

    def _watch_plant(self) -> None:
        if self.done.done() or not self.active or not self.sup.watched(self.plants.binding.trusted):
            return
        self._check_plants()  # also catches a replacement that kept the matched count, and a plant that left
        sup = self.sup  # (a new one if the plant left)
        if sup.next_k is None or self.done.done():
            return
        if sup.plant_unmatched(time.monotonic(), self.sub_meas.get_publisher_count()):
            self._plant_gone(f"no plant on {topics.MEASUREMENT} for {PLANT_GONE_TIMEOUT:g} s")

    def _plant_gone(self, why: str) -> None:
        """The plant run is over (the trusted plant left the graph, or was unmatched for PLANT_GONE_TIMEOUT): wait for
        the next plant, which is trusted and answered as by a freshly started controller."""
        sup = self.sup
        self._fault(sup.next_k or 0, None, "plant_gone", "wait", sup.gone_text(why))
        self.faults.renew()  # the next run's bag holds the next run's events only, as with a fresh controller
        self.last_run = sup.last_run() or self.last_run
        self._new_plant_run()

    # --- who sends measurements (docs/security.md): one trusted publisher of /hdd/measurement per plant run, decided
    # by hdd_common.commander_guard; a second one (or a replacement) stops the controller or holds its last command
    def _measurement_trusted(self, k: int, stamp: tuple[int, int]) -> bool:
        """Per measurement (multi-process): look at the graph again when our reader matched or lost a writer. An
        untrusted one is answered with the held command (hold) and never reaches the law."""
        sup = self.sup
        sup.fault_k, sup.fault_stamp = k, stamp
        if not self.plant_bus_fed:
            plants = self.plants
            matched = plants.matched_now()
            binding = plants.binding  # (TrustBinding.needs_look inline: per measurement, on the loop's path)
            if matched != binding.matched or binding.unsettled:
                self._check_plants(matched)
        sup = self.sup  # (a new one if the plant left)
        if sup.untrusted_k0 is None and not self.done.done():
            return True
        sup.measurements_untrusted += 1
        if not self.done.done():
            u, u_raw, saturated = sup.held_command
            self.pub_cmd.publish(wire.encode_vcm_command(stamp[0], stamp[1], k, self.sample_time, u, u_raw, saturated))
        return False

    def _check_plants(self, matched: int | None = None) -> None:
        # No measurement reaches the law while we wait here (in the executor's callback): name the publishers.
        verdict = self.plants.look(matched)
        sup, binding = self.sup, self.plants.binding
        if sup.plant_left(verdict, binding.matched, self.plant_bus_fed):
            self._plant_gone(f"the trusted plant left {topics.MEASUREMENT}")  # a clean exit leaves the graph at once
            return
        if not binding.is_new(verdict):
            return
        if verdict.fault:
            self._on_plant_untrusted(verdict)
        elif trusted_again(verdict) and sup.untrusted_k0 is not None:
            self._fault(sup.fault_k, sup.fault_stamp, "publisher_trusted", "resume", sup.trust_again(verdict),
                        verdict.publishers())

    def _on_plant_untrusted(self, verdict: Verdict) -> None:
        detail = verdict.detail(topics.MEASUREMENT)
        sup = self.sup
        k, stamp = sup.fault_k, sup.fault_stamp
        action = untrusted_action(self.plant_bus_fed, self.plant_action)
        if action == REFUSE:
            self._fault(k, stamp, verdict.kind, action, detail + "; outside publishers cannot reach this "
                        "controller (loop topics intra-process)", verdict.publishers())
        elif action == STOP:
            self._fault(k, stamp, verdict.kind, action, detail + "; no further command", verdict.publishers())
            self.get_logger().error(f"{detail}; stopped (fault.plant_action = stop)")
            drain([self.faults])
            self.done.set_result(EXIT_FAULT_STOP)
        else:
            sup.distrust()
            self._fault(k, stamp, verdict.kind, action, f"{detail}; every measurement answered with u = "
                        f"{sup.held_command[0]:g} V, the law not updated", verdict.publishers())

    def close(self, drain_timeout: float = 1.0) -> None:
        if self.seek is not None:
            self.seek.close()
        # Let a recorder acknowledge the last commands and states before the writers go (bounded: a dead reader
        # never acknowledges). After SIGINT/SIGTERM the context is still up (ros_runtime handles the signals).
        writers = [w for w in (self.pub_cmd, self.pub_state) if w is not None]
        drain(writers, drain_timeout, {id(w): drain_timeout / 2 for w in writers})
        print(self.sup.stopped_text(self.last_run), file=sys.stderr)  # not logged: the context may be shut down

    def _apply_pending(self, k: int) -> None:
        changes = dict(self.pending)
        self.pending.clear()
        law = dict(changes)
        if "display_rate" in law:  # plumbing: the law never sees it
            self.display.set_rate(float(law.pop("display_rate")))
        if law:
            self.values.update(law)
            self.controller = retuned(self.controller, self.values)
        self.get_logger().info(applied_text(k, changes))

    def _publish(self, sec: int, nanosec: int, k: int, u: float, u_raw: float, saturated: bool,
                 u_inputs: tuple[float, ...], out: ControlOutput | None) -> None:
        """Send u_k, then the state ``out`` when something records it (None: nothing does; the caller asked
        pub_state.wanted() once for this sample, after the display gate's tick)."""
        # The command first: the plant waits on it, the state is only recorded.
        if self.pub_cmd.wanted():
            self.pub_cmd.publish(wire.encode_vcm_command(sec, nanosec, k, self.sample_time, u, u_raw, saturated,
                                                         u_inputs))
        self.sup.held_command = (u, u_raw, saturated)  # what an untrusted measurement is answered with
        if out is not None:
            self.pub_state.publish(wire.encode_control_output(sec, nanosec, k, out))


def _main(executable: str, controller_type: str | None, args: list[str] | None) -> int:
    return run_node("hdd_controller", lambda: ControllerNode(controller_type), args,
                    usage=usage(executable, controller_type), exit_process=True)


def main(args: list[str] | None = None) -> int:
    """`ros2 run hdd_controller_pkg controller`: the law comes from the controller_type parameter."""
    return _main("controller", None, args)


def main_rise_nn(args: list[str] | None = None) -> int:
    """`ros2 run hdd_controller_pkg rise_nn`: controller_type preset to rise_nn."""
    return _main("rise_nn", "rise_nn", args)


def main_pd(args: list[str] | None = None) -> int:
    """`ros2 run hdd_controller_pkg pd`: controller_type preset to pd."""
    return _main("pd", "pd", args)


if __name__ == "__main__":
    sys.exit(main())
