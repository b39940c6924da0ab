"""Plant node: owns simulated time and steps the VCM model in lock-step with the controller.

Per sample k: publish /clock = t_k, the measurement y_k and the plant state; wait for the command answering
sample k; advance the model over [t_k, t_k+1) with it held; repeat until `num_samples` measurements are
answered, then exit 0. The equations live in plant.py; this file only moves messages, as CDR bytes
(hdd_common.ros.wire) over raw DDS or, in composed mode, the intra-process bus (hdd_common.ros.loop_transport).
What to do when is decided without ROS: the phases in supervisor.py, the commands and the commanders in
plant_run.py, the words in run_messages.py.
"""
from __future__ import annotations

import sys
import time
from collections import ChainMap
from functools import partial

from hdd_common import topics
from hdd_common.display import DisplayGate
from hdd_common.histogram import LatencyHistogram
from hdd_common.loop_supervision import (EXIT_FAULT_STOP, EXIT_NO_PEER, EXIT_USAGE, FAULT_TOPIC, applied_text)
from hdd_common.ros import ros_params, wire
from hdd_common.ros.fault_reporter import FaultReporter, drain
from hdd_common.ros.loop_transport import IntraProcessBus, LoopPublisher, create_loop_subscription
from hdd_common.ros.managed_node import ManagedLoopNode, destroy_loop_entities
from hdd_common.ros.recorder_match import recorder_reads
from hdd_common.ros.ros_runtime import run_node
from hdd_common.ros.trusted_topic import TrustedTopic
from hdd_common.sim_time import stamp_at, stamper
from hdd_interfaces.msg import Measurement, PlantState, VcmCommand
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from hdd_plant_pkg import parameters, run_messages
from hdd_plant_pkg.factory import make_plant, retuned
from hdd_plant_pkg.node_settings import split_changes
from hdd_plant_pkg.plant_run import (ACCEPT_RESTART, APPLY, CONTROLLER_LEFT, INPUTS_MISMATCH, SAMPLE_TIME_MISMATCH,
                                     STALE, Advance, Effect, Fault, Finish, Log, PlantRun, Resend, StartHold,
                                     StopHold, commanders_allow_start, commanders_look, drain_plan, naming_timeout,
                                     trusted_again)
from hdd_plant_pkg.supervisor import (COMMAND_TIMEOUT, FAULT_HOLD, HANDSHAKE_TIMEOUT, LOG_WAITING,
                                      START, STARTUP_TIMEOUT, PlantSupervisor)
from hdd_plant_pkg.usage import usage

ROUND_TRIP_BINS = 100_000  # 1-us bins of the round-trip histogram (0.1 s)


class PlantNode(ManagedLoopNode):
    """Managed node (hdd_common.ros.managed_node): configure makes the model and the loop topics, activate runs
    num_samples samples from sample 0. With autostart (`ros2 run`) the process exits at the end of its run;
    managed (autostart:=false) it goes back to inactive and a new activate runs again from sample 0."""

    def __init__(self, bus: IntraProcessBus | None = None, **node_kwargs) -> None:
        super().__init__("hdd_plant", **node_kwargs)
        self.t_joined = time.monotonic()  # our participant is on the domain from here on (fault.discovery_wait)
        physics, plumbing = ros_params.declare_checked(self, parameters.PARAMETERS, parameters.NODE_PARAMETERS,
                                                       parameters.validate_values)
        self.values = physics
        self.plumbing = plumbing
        self.bus = bus
        # Composed mode: commands come over the in-process bus, which no outside publisher reaches, so an outside
        # publisher is reported and needs no action (its messages are refused by construction).
        self.bus_fed = bus is not None
        self.autostart = bool(plumbing["autostart"])
        self.executor_kind = str(plumbing["executor"])
        self.faults = FaultReporter(self, "hdd_plant")
        self.pub_fault = self.faults  # what recorder_match and the drain look at
        self.configured = False
        self.runs = 0  # activations so far
        self.last_exit_code: int | None = None  # of the last run (managed: the process goes on)
        self.watchdog = None
        self.holds: dict[str, object] = {}  # the timers of the holds under way (plant_run.StartHold)
        self.finished = True  # no run in progress (until an activate)
        self.undrained = False  # a managed run ended without waiting for its readers' acknowledgements (_finish)
        self.k = 0
        self.t_run0 = 0.0
        self.sup: PlantSupervisor | None = None  # the run's phases, made by each activate
        self.run: PlantRun | None = None  # the run's commands and counters, made by each configure and activate
        self.round_trips = LatencyHistogram(ROUND_TRIP_BINS)
        # Runtime changes: validated when set, applied once between advancing sample k and measuring k+1.
        self.pending: dict[str, object] = {}
        ros_params.change_validator(self, (*parameters.PARAMETERS, *parameters.NODE_PARAMETERS),
                                    parameters.validate_values, self.values, ChainMap(self.values, self.plumbing),
                                    self.pending)
        self.start(self.autostart)

    # --- lifecycle (hdd_common.ros.managed_node)
    def configure_loop(self) -> None:
        """Read and validate the parameters in effect, make the model and the loop topics."""
        plumbing = self._read_parameters()
        warm = make_plant(self.values)  # a throwaway plant: load the compiled kernels now, not in sample 0 (~0.3 s)
        warm.measure(0)
        warm.advance(0.0)
        if not self.configured:
            self._create_loop_topics(plumbing)
        self.configured = True
        self.runs = 0

    def _read_parameters(self) -> dict[str, object]:
        """The parameters in effect (those set since the last read included), validated; returns the plumbing."""
        physics, plumbing = ros_params.read_checked(self, parameters.PARAMETERS, parameters.NODE_PARAMETERS,
                                                    parameters.validate_values)
        self.pending.clear()
        self.values.clear()
        self.values.update(physics)
        self.plumbing.clear()
        self.plumbing.update(plumbing)
        settings, _display_rate, _rest = split_changes(plumbing)  # command_timeout, safe_action, ...
        for attr, value in settings.items():
            setattr(self, attr, value)
        self.wait_for_recorder = bool(plumbing["wait_for_recorder"])
        self.plant = make_plant(physics)
        self.sample_time = float(physics["sample_time"])
        self.plant_inputs = int(getattr(self.plant, "num_inputs", 1))  # commands per sample it takes (u_inputs)
        self.num_samples = int(physics["num_samples"])
        self._stamp = stamper(self.sample_time)
        self.run = PlantRun(self.sample_time, self.plant_inputs, self.safe_action, self._command_limit())
        if self.configured:
            self.display.set_rate(float(plumbing["display_rate"]))
        return plumbing

    def _command_limit(self) -> float:
        return self.command_limit * float(self.values["u_max"])

    def _create_loop_topics(self, plumbing: dict[str, object]) -> None:
        bus = self.bus
        qos = QoSProfile(depth=topics.LOCKSTEP_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_clock = LoopPublisher(self, Clock, topics.CLOCK, qos, bus)
        self.display = DisplayGate(float(plumbing["display_rate"]))  # the display mirrors (hdd_common.display)
        self.pub_state = LoopPublisher(self, PlantState, topics.PLANT_STATE, qos, bus, display=self.display)
        self.pub_meas = LoopPublisher(self, Measurement, topics.MEASUREMENT, qos, bus, lock_step=True,
                                      display=self.display)
        self.sub_cmd = create_loop_subscription(self, VcmCommand, topics.COMMAND, self._on_command, qos, bus)
        # Who commands the plant (docs/security.md): one trusted publisher of /hdd/command (commander_guard).
        self.commanders = TrustedTopic(self, topics.COMMAND, self.sub_cmd, self.bus_fed)
        if bus is not None:
            bus.attach(self)

    def activate_loop(self) -> None:
        """A run from sample 0: a fresh model (the first run's is the one configure made), every counter at zero."""
        self._cancel(self.watchdog, *self.holds.values())  # the last run's (cancelled) timers
        self.watchdog, self.holds = None, {}
        self._read_parameters()  # those set while inactive included; a fresh model and fresh counters
        self.faults.renew()  # the run's bag holds its own fault events only, as with a fresh plant
        self.runs += 1
        self.discovery_wait = float(self.plumbing["fault.discovery_wait"])
        self.discovery_logged = False
        self.commanders.release()  # the first commander seen alone is trusted
        now = time.monotonic()
        self.sup = PlantSupervisor(self.command_timeout, self.startup_timeout, self.recovery_timeout,
                                   self.discovery_wait, self.t_joined, self.bus_fed)
        self.sup.begin(now)
        self.k = 0  # sample whose command we wait for
        self.finished = False
        self.t_run0 = 0.0
        self.round_trips = LatencyHistogram(ROUND_TRIP_BINS)  # measurement k published -> command k received
        self._t_meas = 0
        self.watchdog = self.create_timer(0.05, self._watchdog)
        self._log_waiting(now)

    def deactivate_loop(self) -> None:
        self.finished = True  # commands are ignored from now on
        if self.sup is not None and not self.sup.done:
            self.sup.finish()
        self._stop_timers()

    def cleanup_loop(self) -> None:
        for timer in (self.watchdog, *self.holds.values()):
            if timer is not None:
                self.destroy_timer(timer)
        self.watchdog, self.holds = None, {}
        self.close()
        if self.bus is None:
            destroy_loop_entities(self, self.pub_clock, self.pub_state, self.pub_meas, self.sub_cmd)
        self.configured = False

    @property
    def t_wait(self) -> float:
        """Wall time of the last progress (the last sample advanced, at the end: the run's end)."""
        return self.t_run0 if self.sup is None else self.sup.t_wait

    def _log_waiting(self, now: float) -> None:
        self.get_logger().info(run_messages.waiting(self.sup, now, self.k, self.startup_timeout,
                                                    self.wait_for_recorder))

    # --- start-up: wait until every peer is matched, because a reliable message sent before matching is lost
    def _peers_ready(self) -> bool:
        if not (self.pub_meas.get_subscription_count() >= 1 + self.wait_for_recorder
                and self.sub_cmd.get_publisher_count() >= 1):
            return False
        # The recorder itself, not just any reader (recorder_match's docstring).
        return not self.wait_for_recorder or all(recorder_reads(self, pub, topic) for pub, topic in (
            (self.pub_meas, topics.MEASUREMENT), (self.pub_state, topics.PLANT_STATE),
            (self.pub_clock, topics.CLOCK), (self.pub_fault, FAULT_TOPIC)))

    def _ready_to_run(self) -> bool:
        """Peers matched and the commander trusted (plant_run.commanders_allow_start)."""
        if not self._peers_ready():
            return False
        self._check_commanders()
        return commanders_allow_start(self.sup, self.bus_fed, self.commanders.binding.trusted)

    def _watchdog(self) -> None:
        """Every 50 ms: what the supervisor makes of the time and the graph (hdd_plant_pkg.supervisor)."""
        now = time.monotonic()
        sup = self.sup
        if not sup.started:
            ready = self._ready_to_run()
            if self.finished:
                return
            if sup.discovery_waited(now) or not ready:
                self.discovery_logged = self.discovery_logged or not ready
            elif not self.discovery_logged:
                self.discovery_logged = True
                self.get_logger().info(f"peers matched; looking for other publishers of {topics.COMMAND} until "
                                       f"{self.discovery_wait:g} s after start-up (fault.discovery_wait)")
            step = sup.waiting_look(now, ready)
            if step == START:
                self.get_logger().info(f"starting {self.num_samples} samples at Te = {self.sample_time:g} s")
                self.t_run0 = now
                self._publish(0)
            elif step == STARTUP_TIMEOUT:
                self._finish(EXIT_NO_PEER, run_messages.no_peer(self.startup_timeout, self.wait_for_recorder))
            elif step == LOG_WAITING:
                self._log_waiting(now)
            return
        if sup.paused:
            ready = self._ready_to_run()
            if not self.finished:
                self._act(self.run.paused_look(sup, now, ready, self.k, self.wait_for_recorder,
                                               self.commanders.binding.trusted))
            return
        self._check_commanders()
        if self.finished or sup.paused:
            return
        step = sup.running_look(now, self.k)
        if step == HANDSHAKE_TIMEOUT:
            self._finish(EXIT_NO_PEER, run_messages.no_handshake(self.startup_timeout))
        elif step == COMMAND_TIMEOUT:
            self._act(self.run.command_timeout(sup, now, self.k))

    # --- faults (docs/faults.md): plant_run decides, _act carries its effects out in order
    def _act(self, effects: list[Effect]) -> None:
        for effect in effects:
            if isinstance(effect, Fault):
                self._fault(effect.kind, effect.action, effect.detail, effect.publishers, effect.harmless)
            elif isinstance(effect, Finish):
                self._finish(effect.code, effect.text)
            elif isinstance(effect, Advance):
                self._advance(effect.u)
            elif isinstance(effect, StartHold):
                self.holds[effect.which] = self.create_timer(self.fault_step_period,
                                                             partial(self._hold_tick, effect.which))
            elif isinstance(effect, StopHold):
                self._cancel(self.holds.pop(effect.which, None))
            elif isinstance(effect, Resend) and self.pub_meas.wanted():
                sec, nanosec = self._stamp(self.k)
                self.pub_meas.publish(wire.encode_measurement(sec, nanosec, self.k, self.sample_time,
                                                              self.plant.measure(self.k)))
                self._t_meas = time.perf_counter_ns()
            elif isinstance(effect, Log):
                self.get_logger().info(effect.text)

    def _fault(self, kind: str, action: str, detail: str, publishers: list[str] | None = None,
               harmless: bool = False) -> None:
        """``harmless``: reported, but no sample was affected (the run's exit code stays 0)."""
        run = self.run
        run.fault_events += 0 if harmless else 1
        self.faults.report(self.k, stamp_at(self.k, self.sample_time), kind, action, detail, run.ignored,
                           run.refused, publishers)

    def _hold_tick(self, which: str) -> None:
        """A hold's timer (fault or untrusted): one sample advanced with the safe or held command."""
        if not self.finished:
            self._act(self.run.hold_tick(self.sup, which, time.monotonic()))

    def _command_trusted(self) -> bool:
        """Per command (multi-process): look at the graph again when our reader matched or lost a writer, so a
        rogue is caught at the first command after its writer matched ours (0.8 us per command otherwise)."""
        if not self.bus_fed:
            commanders = self.commanders
            matched = commanders.matched_now()
            binding = commanders.binding  # (TrustBinding.needs_look inline: per command, on the loop's path)
            if matched != binding.matched or binding.unsettled:
                self._check_commanders(matched)
        if self.sup.untrusted_since is None and not self.finished:
            return True
        self.sup.refused_untrusted()
        return False

    def _check_commanders(self, matched: int | None = None) -> None:
        """Who commands the plant (docs/security.md): one trusted publisher of /hdd/command; a second one (or a
        replacement) stops the run or holds the last command; a clean exit of the controller pauses the run."""
        if self.finished:
            return
        sup, commanders, run = self.sup, self.commanders, self.run
        binding = commanders.binding
        verdict = commanders.look(matched, naming_timeout(sup, self.accept_restarted, binding.trusted))
        step = commanders_look(verdict, sup, self.accept_restarted, self.bus_fed, binding.matched,
                               self._measurement_rogue)
        if step == CONTROLLER_LEFT:
            left = binding.trusted
            commanders.release()  # the next commander seen alone is trusted, as at start-up
            self._act(run.controller_left(sup, time.monotonic(), self.k, [left.label()] if left else []))
            return
        if step == ACCEPT_RESTART:
            # Logged now; the fault event is the controller_resumed one that follows (it names both publishers),
            # so that a restart reads command_timeout -> controller_resumed (docs/faults.md).
            binding.guard.accept(verdict.others[0])
            run.replacement = (run_messages.restart_accepted(verdict), verdict.publishers())
            self.get_logger().warning(f"fault {run.replacement[0]} at sample {self.k} -> accept")
            verdict = commanders.judge()
        if not binding.is_new(verdict):
            return
        if verdict.fault:
            self._act(run.untrusted(sup, verdict, time.monotonic(), self.k, self.bus_fed, self.commander_action))
        elif trusted_again(verdict, sup):
            self._act(run.trusted_again(sup, verdict, self.k))

    def _measurement_rogue(self) -> bool:
        """Another publisher of /hdd/measurement than ours is on the graph (plant_run.commanders_look)."""
        return len(self.get_publishers_info_by_topic(topics.MEASUREMENT)) > 1

    def _cancel(self, *timers: object) -> None:
        for timer in timers:
            if timer is not None:
                timer.cancel()
                self.destroy_timer(timer)

    def _stop_timers(self) -> None:
        for timer in (self.watchdog, *self.holds.values()):
            if timer is not None:
                timer.cancel()

    # --- the loop
    def _publish(self, k: int) -> None:
        """Measure sample k and send it: /clock, y_k, then (recorded) the true state."""
        sec, nanosec = self._stamp(k)
        self.display.tick()
        y = self.plant.measure(k)
        state = self.plant.last_sample if self.pub_state.wanted() else None  # the true state only for a reader
        if self.pub_clock.wanted():  # first: the recorder's sim-time log stamps follow /clock
            self.pub_clock.publish(wire.encode_clock(sec, nanosec))
        if self.pub_meas.wanted():  # then y, so the controller starts before the state is sent (+6 %)
            self.pub_meas.publish(wire.encode_measurement(sec, nanosec, k, self.sample_time, y))
            self._t_meas = time.perf_counter_ns()
        if state is not None:  # the true state is only recorded: sent after y, off the critical path
            self.pub_state.publish(wire.encode_plant_sample(sec, nanosec, state))

    def _on_command(self, data: bytes) -> None:
        try:
            try:
                _sec, _nanosec, sample, sample_time, u, u_inputs = wire.decode_vcm_command_inputs(data)
            except ValueError:  # not our layout (big-endian, XCDR2...): rclpy reads it
                _sec, _nanosec, sample, sample_time, u, u_inputs = wire.decode_or_fallback(
                    data, wire.decode_vcm_command_inputs, VcmCommand)
        except ValueError as exc:
            self.run.ignored += 1
            self.get_logger().warning(f"unreadable command ignored: {exc}", throttle_duration_sec=1.0)
            return
        run = self.run
        if self.finished:  # no run (inactive, or over): never applied
            run.ignored += 1
            return
        if not self._command_trusted():
            return
        order = run.judge_order(self.k, self.sup.phase, sample, sample_time, u_inputs)
        if order is not APPLY:
            self._not_applied(order, sample_time, u_inputs)
            return
        round_trip_ns = time.perf_counter_ns() - self._t_meas
        if self.sup.phase is FAULT_HOLD:
            self._act(run.answered_in_fault(self.sup, self.k))
        bad = run.bad_command(u, u_inputs)
        if bad is not None:
            self._fault("bad_command", self.safe_action, run_messages.bad_command(bad, self.command_limit))
            if self.safe_action == "stop":
                self._finish(EXIT_FAULT_STOP, f"bad command {bad!r} for sample {self.k}")
                return
            u, u_inputs = run.safe_u(), ()
        self._advance(u, u_inputs, round_trip_ns)

    def _not_applied(self, order: str, sample_time: float, u_inputs: tuple[float, ...]) -> None:
        if order == SAMPLE_TIME_MISMATCH:
            self._finish(EXIT_USAGE, run_messages.sample_time_mismatch(self.sample_time, sample_time))
        elif order == INPUTS_MISMATCH:
            self._finish(EXIT_USAGE, run_messages.inputs_mismatch(len(u_inputs), self.plant_inputs))
        elif order == STALE:
            # A (restarted) controller is working through measurements already run with the safe command (in fault
            # hold): stop advancing so that it catches up with the sample we wait on.
            self.sup.stale_command(time.monotonic())

    def _advance(self, u: float, u_inputs: tuple[float, ...] = (), round_trip_ns: int = -1) -> None:
        """Step to sample k+1: u held over the sample on every plant input, or (u_inputs) one command per input
        (the benchmark plant's sub-samples, as the engine's run_benchmark_loop applies them). ``round_trip_ns``:
        how long the command answering sample k took (-1: a sample advanced without one, in fault)."""
        if u_inputs:
            self.plant.advance_commands(u_inputs)
        else:
            self.plant.advance(u)
        self.k += 1
        if self.pending:
            self._apply_pending()
        if self.k >= self.num_samples:
            self.sup.t_wait = now = time.monotonic()
            self.round_trips.note(round_trip_ns)
            run = self.run
            p50, p99 = self.round_trip_percentiles()
            self._finish(run.end_code(), run_messages.run_complete(
                self.k, self.k / max(now - self.t_run0, 1e-9), p50, p99, run.ignored, run.refused, run.fault_events))
            return
        self._publish(self.k)
        # The bookkeeping after the publish: the controller is already computing (each microsecond spent before the
        # publish is one the loop waits for, and Python on the loop's path runs several times slower than in a
        # micro-benchmark; docs/performance.md).
        self.sup.t_wait = time.monotonic()
        self.round_trips.note(round_trip_ns)

    def round_trip_percentiles(self) -> tuple[float, float]:
        """(p50, p99) [us] of measurement-published -> command-received over the run (nan before any)."""
        p50, p99 = self.round_trips.percentiles((0.5, 0.99))
        return (p50, p99)

    def _apply_pending(self) -> None:
        applied = dict(self.pending)
        self.pending.clear()
        settings, display_rate, changes = split_changes(applied)  # changes: the plant's physics
        for attr, value in settings.items():
            setattr(self, attr, value)
        if display_rate is not None:
            self.display.set_rate(display_rate)
        sup = self.sup
        sup.command_timeout, sup.startup_timeout = self.command_timeout, self.startup_timeout
        sup.recovery_timeout = self.recovery_timeout
        if changes:
            self.values.update(changes)
            self.plant = retuned(self.plant, self.values)
            self.num_samples = int(self.values["num_samples"])
        self.run.safe_action, self.run.limit = self.safe_action, self._command_limit()
        self.get_logger().info(applied_text(self.k, applied))

    # --- the end of a run
    def _finish(self, code: int, text: str) -> None:
        """End of the run (complete, or stopped): drain, then exit with ``code`` (autostart) or, managed, go back to
        inactive with the code kept in ``last_exit_code`` (logged) for the next activate."""
        if self.finished:
            return
        if code == 0:  # two call sites: rclpy refuses one that logs at two severities (a managed plant's runs)
            self.get_logger().info(text)
        else:
            self.get_logger().error(text)
        self.finished = True
        self.sup.finish()
        self._stop_timers()
        self.last_exit_code = code
        if self.autostart:
            self._drain()
            if not self.done.done():
                self.done.set_result(code)
            return
        # Managed, the writers stay (a reliable writer repeats until every reader acknowledged): the drain waits
        # until they are destroyed (cleanup) or the process ends, not here, where it held up the next run by the
        # controller's acknowledgements (they come with a heartbeat, 1.4-2.8 s).
        self.undrained = True
        self.get_logger().info(f"run {self.runs} ended with exit code {code}; inactive until the next activate")
        self.trigger_deactivate()

    def close(self) -> None:
        """Before the writers go (cleanup, the process's end): the drain a managed run's end left out (_finish)."""
        if self.undrained:
            self._drain()

    def _drain(self, timeout: float = 3.0) -> None:
        """Before exiting, let every reader acknowledge what we published (plant_run.drain_plan); bounded."""
        self.undrained = False
        writers, bounds = drain_plan(self.pub_state, self.pub_clock, self.pub_meas, self.run.controller_silent,
                                     self.wait_for_recorder)
        drain((*writers, self.faults), timeout, bounds)


def main(args: list[str] | None = None) -> int:
    return run_node("hdd_plant", PlantNode, args, usage=usage(), exit_process=True)


if __name__ == "__main__":
    sys.exit(main())
