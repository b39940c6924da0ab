"""Controller node: answers each measurement y_k with the saturated VCM command u_k.

`controller_type` selects the law (rise_nn or pd); the console scripts `rise_nn` and `pd` preset it. The laws
live in controllers.py (RISE in rise.py, NN in nn.py, PD in pd.py); this file only moves messages, as CDR bytes
(hdd_common.ros.wire) over raw DDS or, in composed mode, the intra-process bus (hdd_common.ros.loop_transport).
"""
from __future__ import annotations

import math
import sys
import time

from hdd_common import topics
from hdd_common.ros import ros_params, wire
from hdd_common.display import DisplayGate
from hdd_common.commander_guard import ABSENT, Verdict, publishers_of
from hdd_common.ros.fault_reporter import FaultReporter, drain
from hdd_common.loop_supervision import EXIT_FAULT_STOP, FAULT_TOPIC, TrustBinding, trusted_again
from hdd_common.ros.loop_transport import IntraProcessBus, LoopPublisher, create_loop_subscription, matched_writer_count
from hdd_common.ros.managed_node import ManagedLoopNode, destroy_loop_entities
from hdd_common.node_cli import NodeUsage, TopicUse
from hdd_common.ros.recorder_match import recorder_reads
from hdd_common.ros.ros_runtime import StartupError, run_node
from hdd_interfaces.msg import ControllerState, Measurement, VcmCommand
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy

from hdd_controller_pkg import parameters
from hdd_controller_pkg.controllers import ControlOutput, make_controller, retuned
from hdd_controller_pkg.seek_action import SeekActionServer

# s: a plant run is over when no plant publishes measurements for this long; the controller then waits for the next
PLANT_GONE_TIMEOUT = 2.0


class ControllerNode(ManagedLoopNode):
    """Managed node (hdd_common.ros.managed_node): configure makes the law and the loop topics, activate answers
    measurements. It outlives plant runs: each new plant's run starts the law from its initial state."""

    def __init__(self, controller_type: str | None = None, bus: IntraProcessBus | None = None,
                 **node_kwargs) -> None:
        super().__init__("hdd_controller", **node_kwargs)
        self.bus = bus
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
        self.pub_cmd = self.pub_state = self.sub_meas = self.plant_watch = None
        self.next_k: int | None = None
        self.ignored = self.refused = 0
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
        law = {spec.name: self.get_parameter(spec.name).value for spec in parameters.PARAMETERS}
        plumbing = {spec.name: self.get_parameter(spec.name).value for spec in parameters.NODE_PARAMETERS}
        reasons = parameters.validate_values(law)
        if reasons:
            raise StartupError("; ".join(reasons))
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
        self._plants_matched_now = matched_writer_count(self.sub_meas)  # read per measurement
        self.plant_watch = self.create_timer(0.1, self._watch_plant)
        self.plant_bus_fed = bus is not None  # composed: measurements come over the bus, outsiders cannot reach us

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
        self.next_k = None
        self.last_y: float | None = None  # last good measurement (held for a refused one)
        self.plant_seen_at: float | None = None  # last wall time a plant publisher was matched, once running
        self.plant_binding = TrustBinding()
        self.plant_untrusted_k0: int | None = None  # first sample answered untrusted; None = trusted
        self.held_command: tuple[float, float, bool] = (0.0, 0.0, False)  # (u, u_raw, saturated) last computed
        self.measurements_untrusted = 0
        self._fault_k, self._fault_stamp = 0, None
        self.ignored = 0
        self.refused = 0  # non-finite measurements (answered with the last command, the law not updated)

    def _wait_for_recorder(self, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        # The recorder itself, not just any reader (recorder_match's docstring).
        while not (self.pub_cmd.get_subscription_count() >= 2
                   and recorder_reads(self, self.pub_cmd, topics.COMMAND)
                   and recorder_reads(self, self.pub_state, topics.CONTROLLER_STATE)):
            if time.monotonic() > deadline:
                raise StartupError("no recorder subscribed to the command and controller-state topics")
            time.sleep(0.005)  # matching happens in the middleware's threads, not in this executor

    def _on_measurement(self, data: bytes) -> None:
        if not self.active:
            return  # inactive (a manager deactivated us): no answer, the plant's command_timeout decides
        try:
            try:
                sec, nanosec, k, sample_time, y = wire.decode_measurement(data)
            except ValueError:  # not our layout (big-endian, XCDR2...): rclpy reads it
                sec, nanosec, k, sample_time, y = wire.decode_or_fallback(data, wire.decode_measurement, Measurement)
        except ValueError as exc:
            self.ignored += 1
            self.get_logger().warning(f"unreadable measurement ignored: {exc}", throttle_duration_sec=1.0)
            return
        stamp = (sec, nanosec)
        if not self._measurement_trusted(k, stamp):
            return
        if sample_time != self.sample_time:
            self.get_logger().error(
                f"sample_time mismatch: controller {self.sample_time:g} s, plant {sample_time:g} s; "
                "give both nodes the same sample_time")
            if not self.done.done():
                # One command carrying our sample time, so that the plant refuses the pair too.
                self.pub_cmd.publish(wire.encode_vcm_command(sec, nanosec, k, self.sample_time, 0.0, 0.0, False))
                # Exiting at once could take the unsent command with us: the plant would never learn why.
                self.pub_cmd.wait_for_all_acked(Duration(seconds=5.0))
                self.done.set_result(2)
            return
        if k == 0 and self.next_k is not None:
            # Sample 0 again from the trusted plant: a new run of it (a managed plant activated again). Answered as
            # a freshly started controller would.
            self._new_plant_run()
            self._fault_k, self._fault_stamp = k, stamp
        if self.next_k is not None and k != self.next_k:
            if k < self.next_k:
                self.ignored += 1  # stale or duplicated: never computed twice
                return
            # Ahead: the plant ran samples with its safe command while we were silent (a stall longer than its
            # command_timeout). The law cannot skip samples: start it again at k.
            self._fault(k, stamp, "measurement_gap", "restart",
                        f"samples {self.next_k}..{k - 1} ran without this controller; law restarted at {k}")
            self.controller = make_controller(self.values)
            self.next_k, self.last_y = None, None
        if not math.isfinite(y):
            self.refused += 1
            if self.last_y is None:  # nothing to hold yet: answer zero, start at the next good measurement
                self.pub_cmd.publish(wire.encode_vcm_command(sec, nanosec, k, self.sample_time, 0.0, 0.0, False))
                self._fault(k, stamp, "bad_measurement", "zero", f"measurement y = {y!r} refused")
                return
            # The law sees the last good measurement instead (its samples stay contiguous, its state finite).
            self._fault(k, stamp, "bad_measurement", "hold",
                        f"measurement y = {y!r} refused; the law gets the last good y = {self.last_y:g}")
            y = self.last_y
        if self.next_k is None:
            if self.wait_for_recorder:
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
        self.next_k, self.last_y = k + 1, y
        self._publish(sec, nanosec, k, u, u_raw, saturated, u_inputs, out if state_wanted else None)

    def _fault(self, k: int, stamp: tuple[int, int] | None, kind: str, action: str, detail: str,
               publishers: list[str] | None = None) -> None:
        self.faults.report(k, stamp, kind, action, detail, self.ignored, self.refused, publishers)

    def _watch_plant(self) -> None:
        if self.done.done() or not self.active:
            return
        if self.next_k is None and self.plant_binding.trusted is None:
            return  # no plant run yet: the first plant seen alone is trusted at its first measurement
        if self.next_k is not None:
            # Found between measurements: the law already served the last one, so the fault acts from the
            # next (its event names the first sample the law does not see).
            self._fault_k = self.next_k
        self._check_plants()  # also catches a replacement that kept the matched count, and a plant that left
        if self.next_k is None or self.done.done():
            return
        now = time.monotonic()
        if self.sub_meas.get_publisher_count() > 0 or self.plant_seen_at is None:
            self.plant_seen_at = now
        elif now - self.plant_seen_at > PLANT_GONE_TIMEOUT:
            self._plant_gone(f"no plant on {topics.MEASUREMENT} for {PLANT_GONE_TIMEOUT:g} s")

    def _plant_gone(self, why: str) -> None:
        """The plant run is over (the trusted plant left the graph, or was unmatched for PLANT_GONE_TIMEOUT): wait for
        the next plant, which is trusted and answered as by a freshly started controller."""
        last = "before its first sample" if self.next_k is None else f"after sample {self.next_k - 1}"
        self._fault(self.next_k or 0, None, "plant_gone", "wait",
                    f"{why} {last}; {self.ignored} measurements ignored, {self.refused} refused; the next plant's run "
                    "starts the law from its initial state")
        self.faults.renew()  # the next run's bag holds the next run's events only, as with a fresh controller
        if self.next_k is not None:
            self.last_run = (self.next_k, self.ignored, self.refused)
        self._new_plant_run()

    # --- who sends measurements (docs/security.md): one trusted publisher of /hdd/measurement per plant run, decided
    # by hdd_common.commander_guard; a second one (or a replacement) stops the controller or holds its last command
    def _measurement_trusted(self, k: int, stamp: tuple[int, int]) -> bool:
        """Per measurement (multi-process): look at the graph again when our reader matched or lost a writer. An
        untrusted one is answered with the held command (hold) and never reaches the law."""
        self._fault_k, self._fault_stamp = k, stamp
        if not self.plant_bus_fed:
            matched = self._plants_matched_now()
            binding = self.plant_binding  # (TrustBinding.needs_look inline: per measurement, on the loop's path)
            if matched != binding.matched or binding.unsettled:
                self._check_plants(matched)
        if self.plant_untrusted_k0 is None and not self.done.done():
            return True
        self.measurements_untrusted += 1
        if not self.done.done():
            u, u_raw, saturated = self.held_command
            self.pub_cmd.publish(wire.encode_vcm_command(stamp[0], stamp[1], k, self.sample_time, u, u_raw, saturated))
        return False

    def _judge_plants(self, matched: int | None = None) -> Verdict:
        listed = publishers_of(self.get_publishers_info_by_topic(topics.MEASUREMENT))
        if not self.plant_bus_fed:
            matched = self.sub_meas.get_publisher_count() if matched is None else matched
        return self.plant_binding.check(listed, matched if not self.plant_bus_fed else None)

    def _check_plants(self, matched: int | None = None) -> None:
        binding = self.plant_binding
        # No measurement reaches the law while we wait here (in the executor's callback): name the publishers.
        verdict = binding.settle(self._judge_plants(matched), self._judge_plants)
        if (verdict.kind == ABSENT and verdict.trusted is not None and not self.plant_bus_fed
                and binding.matched == 0 and self.plant_untrusted_k0 is None):
            self._plant_gone(f"the trusted plant left {topics.MEASUREMENT}")  # a clean exit leaves the graph at once
            return
        if not binding.is_new(verdict):
            return
        if verdict.fault:
            self._on_plant_untrusted(verdict)
        elif trusted_again(verdict) and self.plant_untrusted_k0 is not None:
            self._fault(self._fault_k, self._fault_stamp, "publisher_trusted", "resume",
                        f"{verdict.detail(topics.MEASUREMENT)} again; {self.measurements_untrusted} measurements "
                        "answered with the held command", verdict.publishers())
            self.plant_untrusted_k0 = None

    def _on_plant_untrusted(self, verdict: Verdict) -> None:
        detail = verdict.detail(topics.MEASUREMENT)
        k, stamp = self._fault_k, self._fault_stamp
        if self.plant_bus_fed:
            self._fault(k, stamp, verdict.kind, "refuse", detail + "; outside publishers cannot reach this "
                        "controller (loop topics intra-process)", verdict.publishers())
            return
        if self.plant_action == "stop":
            self._fault(k, stamp, verdict.kind, "stop", detail + "; no further command", verdict.publishers())
            self.get_logger().error(f"{detail}; stopped (fault.plant_action = stop)")
            drain([self.faults])
            self.done.set_result(EXIT_FAULT_STOP)
            return
        if self.plant_untrusted_k0 is None:
            self.plant_untrusted_k0 = k
        self._fault(k, stamp, verdict.kind, "hold", f"{detail}; every measurement answered with u = "
                    f"{self.held_command[0]:g} V, the law not updated", verdict.publishers())

    def close(self, drain_timeout: float = 1.0) -> None:
        if self.seek is not None:
            self.seek.close()
        # Let a recorder acknowledge the last commands and states before the writers go (bounded: a dead reader
        # never acknowledges). After SIGINT/SIGTERM the context is still up (ros_runtime handles the signals).
        writers = [w for w in (self.pub_cmd, self.pub_state) if w is not None]
        drain(writers, drain_timeout, {id(w): drain_timeout / 2 for w in writers})
        # printed, not logged: the ROS context may already be shut down
        if self.next_k is None and self.last_run is not None:  # between plant runs: tell how the last one ended
            next_k, ignored, refused = self.last_run
            print(f"[hdd_controller] stopped at sample {next_k}: {ignored} measurements ignored, {refused} refused "
                  "(in the last plant run; none since)", file=sys.stderr)
            return
        where = "before its first sample" if self.next_k is None else f"at sample {self.next_k}"
        print(f"[hdd_controller] stopped {where}: {self.ignored} measurements ignored, "
              f"{self.refused} refused", file=sys.stderr)

    def _apply_pending(self, k: int) -> None:
        changes = dict(self.pending)
        self.pending.clear()
        law = dict(changes)
        if "display_rate" in law:  # plumbing: the law never sees it
            self.display.set_rate(float(law.pop("display_rate")))
        if law:
            self.values.update(law)
            self.controller = retuned(self.controller, self.values)
        self.get_logger().info(f"sample {k}: applied " + ", ".join(f"{n}={v!r}" for n, v in changes.items()))

    def _publish(self, sec: int, nanosec: int, k: int, u: float, u_raw: float, saturated: bool,
                 u_inputs: tuple[float, ...], out: ControlOutput | None) -> None:
        """Send u_k, then the state ``out`` when something records it (None: nothing does; the caller asked
        pub_state.wanted() once for this sample, after the display gate's tick)."""
        # The command first: the plant waits on it, the state is only recorded.
        if self.pub_cmd.wanted():
            self.pub_cmd.publish(wire.encode_vcm_command(sec, nanosec, k, self.sample_time, u, u_raw, saturated,
                                                         u_inputs))
        self.held_command = (u, u_raw, saturated)  # what an untrusted measurement is answered with
        if out is not None:
            self.pub_state.publish(wire.encode_control_output(sec, nanosec, k, out))


def usage(executable: str, controller_type: str | None) -> NodeUsage:
    """`--help` of `ros2 run hdd_controller_pkg <executable>`, generated from parameters.py."""
    preset = (f"controller_type is preset to {controller_type} (a -p controller_type:=... still wins)."
              if controller_type else "The law comes from the controller_type parameter (default rise_nn).")
    program = f"ros2 run hdd_controller_pkg {executable}"
    return NodeUsage(
        program=program, node_name="hdd_controller",
        summary="HDD servo controller: answers each measurement y_k with the saturated VCM command u_k, in "
                "lock-step with the plant. A managed (lifecycle) node that outlives plant runs: each new plant's run is "
                "answered from the law's initial state, as by a freshly started controller. " + preset,
        parameter_groups=(("control-law parameters", parameters.PARAMETERS),
                          ("node parameters", parameters.NODE_PARAMETERS)),
        topics=(TopicUse("sub", topics.MEASUREMENT, "hdd_interfaces/msg/Measurement", "y_k from the plant"),
                TopicUse("pub", topics.COMMAND, "hdd_interfaces/msg/VcmCommand", "u_k answering sample k"),
                TopicUse("pub", topics.CONTROLLER_STATE, "hdd_interfaces/msg/ControllerState",
                         "reference, errors, NN output (recorded)"),
                TopicUse("pub", FAULT_TOPIC, "hdd_interfaces/msg/FaultEvent", "faults (transient local)")),
        exit_codes=((0, "stopped by SIGINT/SIGTERM, or by the lifecycle transition shutdown"),
                    (2, "bad argument or parameter, sample_time mismatch with the plant, or no recorder "
                        "(wait_for_recorder)")),
        notes=("Lifecycle (autostart:=false, `ros2 lifecycle set /hdd_controller configure`): docs/lifecycle.md.",),
        examples=(f"{program}", f"{program} --ros-args -p pd.kp:=3e7 -p u_max:=2.5",
                  f"{program} --ros-args --params-file hdd_tools/config/step.yaml"))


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
