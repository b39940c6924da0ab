"""Plant node: owns simulated time and steps the VCM model in lock-step with the controller.

Per sample k: publish /clock = t_k, the measurement y_k and the plant state; wait for the command answering
sample k; advance the model over [t_k, t_k+1) with it held; repeat until `num_samples` measurements are
answered, then exit 0. The equations live in plant.py; this file only moves messages, as CDR bytes
(hdd_common.ros.wire) over raw DDS or, in composed mode, the intra-process bus (hdd_common.ros.loop_transport).
"""
from __future__ import annotations

import math
import sys
import time
from collections import ChainMap

from hdd_common import topics
from hdd_common.ros import ros_params, wire
from hdd_common.display import DisplayGate
from hdd_common.commander_guard import (ABSENT, NAMING_TIMEOUT, RESTART_NAMING_TIMEOUT, TRUSTED, PublisherGuard,
                                        Verdict, publishers_of)
from hdd_common.ros.fault_reporter import FaultReporter, drain
from hdd_common.histogram import LatencyHistogram
from hdd_common.loop_supervision import (EXIT_FAULT_COMPLETE, EXIT_FAULT_STOP, EXIT_NO_PEER, EXIT_USAGE,
                                         FAULT_TOPIC, TrustBinding)
from hdd_common.ros.loop_transport import IntraProcessBus, LoopPublisher, create_loop_subscription, matched_writer_count
from hdd_common.ros.managed_node import ManagedLoopNode, destroy_loop_entities
from hdd_common.node_cli import NodeUsage, TopicUse
from hdd_common.ros.recorder_match import recorder_reads
from hdd_common.ros.ros_runtime import StartupError, run_node
from hdd_common.sim_time import stamp_at, stamper
from hdd_interfaces.msg import Measurement, PlantState, VcmCommand
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from hdd_plant_pkg import parameters
from hdd_plant_pkg.factory import make_plant, retuned
from hdd_plant_pkg.node_settings import split_changes
from hdd_plant_pkg.supervisor import (ADVANCE, COMMAND_TIMEOUT, FAULT_HOLD, HANDSHAKE_TIMEOUT, LOG_WAITING,
                                      RECOVERY_TIMEOUT, RESUME, RUNNING, START, STARTUP_TIMEOUT, WAITING,
                                      PlantSupervisor)

# s: drain bound of the measurement writer once the controller is silent (_drain): a dead reader never acknowledges
SILENT_CONTROLLER_DRAIN = 0.3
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
        self.autostart = bool(plumbing["autostart"])
        self.executor_kind = str(plumbing["executor"])
        self.faults = FaultReporter(self, "hdd_plant")
        self.pub_fault = self.faults  # what recorder_match and the drain look at
        self.configured = False
        self.runs = 0  # activations so far
        self.last_exit_code: int | None = None  # of the last run (managed: the process goes on)
        self.watchdog = self.fault_timer = self.untrusted_timer = None
        self.finished = True  # no run in progress (until an activate)
        self.undrained = False  # a managed run ended without waiting for its readers' acknowledgements (_finish)
        self.k = 0
        self.t_run0 = 0.0
        self.sup: PlantSupervisor | None = None  # the run's phases, made by each activate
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
        physics = {spec.name: self.get_parameter(spec.name).value for spec in parameters.PARAMETERS}
        plumbing = {spec.name: self.get_parameter(spec.name).value for spec in parameters.NODE_PARAMETERS}
        reasons = parameters.validate_values(physics)
        reasons += [r for spec in parameters.NODE_PARAMETERS if (r := spec.check(plumbing[spec.name])) is not None]
        if reasons:
            raise StartupError("; ".join(reasons))
        self.pending.clear()
        self.values.clear()
        self.values.update(physics)
        self.plumbing.clear()
        self.plumbing.update(plumbing)
        self.command_timeout = float(plumbing["command_timeout"])
        self.startup_timeout = float(plumbing["startup_timeout"])
        self.wait_for_recorder = bool(plumbing["wait_for_recorder"])
        self.safe_action = str(plumbing["fault.safe_action"])
        self.fault_step_period = float(plumbing["fault.step_period"])
        self.recovery_timeout = float(plumbing["fault.recovery_timeout"])
        self.command_limit = float(plumbing["fault.command_limit"])
        self.plant = make_plant(physics)
        self.sample_time = float(physics["sample_time"])
        self.plant_inputs = int(getattr(self.plant, "num_inputs", 1))  # commands per sample it takes (u_inputs)
        self.num_samples = int(physics["num_samples"])
        self._stamp = stamper(self.sample_time)
        if self.configured:
            self.display.set_rate(float(plumbing["display_rate"]))
        return plumbing

    def _create_loop_topics(self, plumbing: dict[str, object]) -> None:
        bus = self.bus
        qos = QoSProfile(depth=topics.LOCKSTEP_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_clock = LoopPublisher(self, Clock, topics.CLOCK, qos, bus)
        self.display = DisplayGate(float(plumbing["display_rate"]))  # the display mirrors (hdd_common.display)
        self.pub_state = LoopPublisher(self, PlantState, topics.PLANT_STATE, qos, bus, display=self.display)
        self.pub_meas = LoopPublisher(self, Measurement, topics.MEASUREMENT, qos, bus, lock_step=True,
                                      display=self.display)
        self.sub_cmd = create_loop_subscription(self, VcmCommand, topics.COMMAND, self._on_command, qos, bus)
        self._commanders_matched_now = matched_writer_count(self.sub_cmd)  # read per command
        if bus is not None:
            bus.attach(self)

    def activate_loop(self) -> None:
        """A run from sample 0: a fresh model (the first run's is the one configure made), every counter at zero."""
        self._cancel(self.watchdog, self.fault_timer, self.untrusted_timer)  # the last run's (cancelled) timers
        self.watchdog = self.fault_timer = self.untrusted_timer = None
        self._read_parameters()  # those set while inactive included; a fresh model
        self.faults.renew()  # the run's bag holds its own fault events only, as with a fresh plant
        self.runs += 1
        self._init_commander_guard(self.plumbing, self.bus)
        now = time.monotonic()
        self.sup = PlantSupervisor(self.command_timeout, self.startup_timeout, self.recovery_timeout,
                                   self.discovery_wait, self.t_joined, self.bus_fed)
        self.sup.begin(now)
        self.k = 0  # sample whose command we wait for
        self.ignored = 0  # stale, duplicated or out-of-order commands
        self.refused = 0  # non-finite or far out-of-range commands (the safe action is applied instead)
        self.fault_events = 0
        self.last_u = 0.0  # last good command applied (the "hold" safe action)
        self.finished = False
        self.controller_silent = False  # in fault for want of commands: its reader will not acknowledge anything
        self.t_run0 = 0.0
        self.round_trips = LatencyHistogram(ROUND_TRIP_BINS)  # measurement k published -> command k received
        self._t_meas = 0
        self.watchdog = self.create_timer(0.05, self._watchdog)
        self._log_waiting(now)

    def deactivate_loop(self) -> None:
        self.finished = True  # commands are ignored from now on
        if self.sup is not None and not self.sup.done:
            self.sup.finish()
        for timer in (self.watchdog, self.fault_timer, self.untrusted_timer):
            if timer is not None:
                timer.cancel()

    def cleanup_loop(self) -> None:
        for timer in (self.watchdog, self.fault_timer, self.untrusted_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self.watchdog = self.fault_timer = self.untrusted_timer = None
        self.close()
        if self.bus is None:
            destroy_loop_entities(self, self.pub_clock, self.pub_state, self.pub_meas, self.sub_cmd)
        self.configured = False

    @property
    def t_wait(self) -> float:
        """Wall time of the last progress (the last sample advanced, at the end: the run's end)."""
        return self.t_run0 if self.sup is None else self.sup.t_wait

    def _log_waiting(self, now: float) -> None:
        """Say what the plant waits for, at once and every WAITING_LOG_PERIOD (a plant alone is not hung)."""
        if self.sup.paused:
            left = self.startup_timeout - (now - self.sup.left_since)
            self.get_logger().info(f"paused at sample {self.k}: waiting for a controller on {topics.COMMAND} "
                                   f"({left:.0f} s left)")
            return
        left = self.startup_timeout - (now - self.sup.t_wait)
        self.get_logger().info(f"waiting for a controller on {topics.COMMAND}"
                               + (" and a recorder" if self.wait_for_recorder else "")
                               + f" (startup_timeout: {left:.0f} s left)")

    # --- start-up: wait until every peer is matched, because a reliable message sent before matching is lost
    def _peers_ready(self) -> bool:
        if not (self.pub_meas.get_subscription_count() >= 1 + self.wait_for_recorder
                and self.sub_cmd.get_publisher_count() >= 1):
            return False
        # The recorder itself, not just any reader (recorder_match's docstring).
        return not self.wait_for_recorder or all(recorder_reads(self, pub, topic) for pub, topic in (
            (self.pub_meas, topics.MEASUREMENT), (self.pub_state, topics.PLANT_STATE),
            (self.pub_clock, topics.CLOCK), (self.pub_fault, FAULT_TOPIC)))

    def _watchdog(self) -> None:
        """Every 50 ms: what the supervisor makes of the time and the graph (hdd_plant_pkg.supervisor)."""
        now = time.monotonic()
        sup = self.sup
        if not sup.started:
            ready = self._peers_ready() and self._commanders_allow_start()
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
                self._finish(EXIT_NO_PEER, f"no controller on {topics.COMMAND} after {self.startup_timeout:g} s"
                             + (" (or no recorder)" if self.wait_for_recorder else ""))
            elif step == LOG_WAITING:
                self._log_waiting(now)
            return
        if sup.paused:
            self._wait_for_new_controller(now)
            return
        self._check_commanders()
        if self.finished or sup.paused:
            return
        step = sup.running_look(now, self.k)
        if step == HANDSHAKE_TIMEOUT:
            self._finish(EXIT_NO_PEER, f"no answer to sample 0 on {topics.COMMAND} within startup_timeout = "
                                       f"{self.startup_timeout:g} s")
        elif step == COMMAND_TIMEOUT:
            self._enter_fault(now)

    # --- faults (docs/faults.md)
    def _fault(self, kind: str, action: str, detail: str, publishers: list[str] | None = None,
               harmless: bool = False) -> None:
        """``harmless``: reported, but no sample was affected (the run's exit code stays 0)."""
        self.fault_events += 0 if harmless else 1
        self.faults.report(self.k, stamp_at(self.k, self.sample_time), kind, action, detail, self.ignored,
                           self.refused, publishers)

    # --- who commands the plant (docs/security.md): one trusted publisher of /hdd/command, decided by
    # hdd_common.commander_guard; a second one (or a replacement) stops the run or holds the last command
    def _init_commander_guard(self, plumbing: dict[str, object], bus: IntraProcessBus | None) -> None:
        self.commander_action = str(plumbing["fault.commander_action"])
        self.accept_restarted = bool(plumbing["fault.accept_restarted_commander"])
        self.discovery_wait = float(plumbing["fault.discovery_wait"])
        self.discovery_logged = False
        # Composed mode: commands come over the in-process bus, which no outside publisher reaches, so an outside
        # publisher is reported and needs no action (its messages are refused by construction).
        self.bus_fed = bus is not None
        self.binding = TrustBinding()
        self.untrusted_timer = None
        self.replacement: tuple[str, list[str]] | None = None  # an accepted restart, told by controller_resumed

    @property
    def guard(self) -> PublisherGuard:
        return self.binding.guard

    def _command_trusted(self) -> bool:
        """Per command (multi-process): look at the graph again when our reader matched or lost a writer, so a
        rogue is caught at the first command after its writer matched ours (0.8 us per command otherwise)."""
        if not self.bus_fed:
            matched = self._commanders_matched_now()
            binding = self.binding  # (TrustBinding.needs_look inline: per command, on the loop's path)
            if matched != binding.matched or binding.unsettled:
                self._check_commanders(matched)
        if self.sup.untrusted_since is None and not self.finished:
            return True
        self.sup.refused_untrusted()
        return False

    def _commanders_allow_start(self) -> bool:
        self._check_commanders()
        if self.bus_fed:  # composed: the commander is the in-process controller whatever else is on the graph
            return True
        return not self.sup.untrusted and self.guard.trusted is not None

    def _judge_commanders(self, matched: int | None = None) -> Verdict:
        listed = publishers_of(self.get_publishers_info_by_topic(topics.COMMAND))
        if not self.bus_fed:
            matched = self.sub_cmd.get_publisher_count() if matched is None else matched
        return self.binding.check(listed, None if self.bus_fed else matched)

    def _check_commanders(self, matched: int | None = None) -> None:
        if self.finished:
            return
        sup = self.sup
        restart = sup.in_fault and self.accept_restarted and self.guard.trusted is not None
        verdict = self.binding.settle(self._judge_commanders(matched), self._judge_commanders,
                                      RESTART_NAMING_TIMEOUT if restart else NAMING_TIMEOUT)
        if (verdict.kind == ABSENT and verdict.trusted is not None and sup.started and not sup.paused
                and self.accept_restarted and not self.bus_fed and self.binding.matched == 0
                and not self._measurement_rogue()):
            self._controller_left()
            return
        if (verdict.fault and verdict.trusted is not None and sup.in_fault and self.accept_restarted
                and len(verdict.others) == 1 and not verdict.unlisted):
            # The trusted commander has been silent for command_timeout: take the newcomer as its restart.
            # Logged now; the fault event is the controller_resumed one that follows (it names both publishers),
            # so that a restart reads command_timeout -> controller_resumed as before (docs/faults.md).
            self.guard.accept(verdict.others[0])
            self.replacement = (f"publisher_replaced: {verdict.detail(topics.COMMAND)}; the new one accepted (the "
                                "trusted one was silent for command_timeout)", verdict.publishers())
            self.get_logger().warning(f"fault {self.replacement[0]} at sample {self.k} -> accept")
            verdict = self._judge_commanders()
        if not self.binding.is_new(verdict):
            return
        if verdict.fault:
            self._on_untrusted(verdict)
        elif verdict.kind == TRUSTED and sup.untrusted:
            self._trust_again(verdict)

    # --- a controller that left the graph (stopped cleanly: Ctrl-C, SIGTERM, lifecycle shutdown): its writer is gone
    # at once, unlike a killed one's (listed until its DDS lease ends, 20 s). Simulated time pauses at sample k; a new
    # controller resumes the run there, as at start-up (fault.accept_restarted_commander; docs/lifecycle.md).
    def _controller_left(self) -> None:
        now = time.monotonic()
        self._cancel(self.fault_timer, self.untrusted_timer)
        self.fault_timer = self.untrusted_timer = None
        fault_k0 = self.sup.controller_left(now, self.k)
        ran_safe = (f"; samples {fault_k0}..{self.k - 1} ran with the safe command ({self.safe_action})"
                    if fault_k0 is not None else "")
        self.controller_silent = False
        left = self.guard.trusted
        self.binding.release()  # the next commander seen alone is trusted, as at start-up
        self._fault("controller_left", "wait", f"the trusted controller left {topics.COMMAND} before answering sample "
                    f"{self.k}{ran_safe}; simulated time paused, waiting up to startup_timeout = "
                    f"{self.startup_timeout:g} s for a new controller", [left.label()] if left else [])

    def _measurement_rogue(self) -> bool:
        """Another publisher of /hdd/measurement than ours is on the graph: the controller that left stopped on it
        (fault.plant_action = stop, its only fault stop), so its leaving is a fault (safe action), not a pause."""
        return len(self.get_publishers_info_by_topic(topics.MEASUREMENT)) > 1

    def _wait_for_new_controller(self, now: float) -> None:
        """Paused: once a new commander is matched both ways (two looks) and trusted, send measurement k again (the
        one the old controller never answered): the new controller's law starts there."""
        ready = self._peers_ready() and self._commanders_allow_start()
        if self.finished:
            return
        paused_at, since = self.sup.left_k, self.sup.left_since
        step = self.sup.paused_look(now, ready)
        if step == RESUME:
            self._fault("controller_resumed", "resume", f"a new controller answers from sample {self.k}; simulated "
                        f"time was paused at sample {paused_at} for {now - since:.1f} s",
                        [self.guard.trusted.label()], harmless=True)
            if self.pub_meas.wanted():
                sec, nanosec = self._stamp(self.k)
                self.pub_meas.publish(wire.encode_measurement(sec, nanosec, self.k, self.sample_time,
                                                              self.plant.measure(self.k)))
                self._t_meas = time.perf_counter_ns()
        elif step == STARTUP_TIMEOUT:
            self._finish(EXIT_NO_PEER, f"no controller on {topics.COMMAND} within startup_timeout = "
                         f"{self.startup_timeout:g} s after the controller left at sample {paused_at}")
        elif step == LOG_WAITING:
            self._log_waiting(now)

    def _on_untrusted(self, verdict: Verdict) -> None:
        detail = verdict.detail(topics.COMMAND)
        if self.bus_fed:
            self._fault(verdict.kind, "refuse", detail + "; outside publishers cannot reach this plant (loop topics "
                        "intra-process)", verdict.publishers(), harmless=True)
            return
        if self.commander_action == "stop":
            self._fault(verdict.kind, "stop", detail, verdict.publishers())
            self._finish(EXIT_FAULT_STOP, f"{detail}; stopped (fault.commander_action = stop)")
            return
        if self.sup.distrust(time.monotonic(), self.k, self.last_u):
            self.untrusted_timer = self.create_timer(self.fault_step_period, self._untrusted_step)
        self._fault(verdict.kind, "hold", f"{detail}; every command refused, u = {self.sup.held_u:g} V held until the "
                    "trusted commander is alone", verdict.publishers())

    def _trust_again(self, verdict: Verdict) -> None:
        self._cancel(self.untrusted_timer)
        self.untrusted_timer = None
        sup = self.sup
        self._fault("publisher_trusted", "resume", f"{verdict.detail(topics.COMMAND)} again; samples "
                    f"{sup.untrusted_k0}..{self.k - 1} ran with u = {sup.held_u:g} V held, "
                    f"{sup.untrusted_refused} commands refused", verdict.publishers())
        if sup.trust_again():
            self._advance(sup.held_u)  # sample k was answered (and refused) already: a fresh one to answer

    def _untrusted_step(self) -> None:
        """While untrusted (hold): advance one sample with the held command, like the command-timeout fault."""
        if self.finished:
            return
        self._hold_step(self.sup.untrusted_look(time.monotonic()), self.sup.held_u,
                        f"commands untrusted since sample {self.sup.untrusted_k0} for longer than")

    def _safe_u(self) -> float:
        return self.last_u if self.safe_action == "hold" else 0.0

    def _enter_fault(self, now: float) -> None:
        self.controller_silent = True
        detail = f"no command for sample {self.k} within command_timeout = {self.command_timeout:g} s"
        self._fault("command_timeout", self.safe_action, detail)
        if self.safe_action == "stop":
            self._finish(EXIT_FAULT_STOP, detail)
            return
        self.sup.enter_fault(now, self.k)
        self.fault_timer = self.create_timer(self.fault_step_period, self._fault_step)

    def _fault_step(self) -> None:
        """In fault: advance one sample with the safe command and publish its measurement (a new controller
        answers whichever measurement it sees first)."""
        if self.finished:
            return
        self._hold_step(self.sup.fault_look(time.monotonic()), self._safe_u(),
                        f"no controller since sample {self.sup.fault_k0} within")

    def _hold_step(self, step: str, u: float, why: str) -> None:
        """One tick of a hold (fault or untrusted): the supervisor's ``step``; ``why`` opens the stop's detail."""
        if step == RECOVERY_TIMEOUT:
            detail = f"{why} fault.recovery_timeout = {self.recovery_timeout:g} s"
            self._fault("recovery_timeout", "stop", detail)
            self._finish(EXIT_FAULT_STOP, detail)
        elif step == ADVANCE:
            self._advance(u)

    def _leave_fault(self, fault_k0: int) -> None:
        self._cancel(self.fault_timer)
        self.fault_timer = None
        note, publishers = self.replacement or ("", [])
        self.replacement = None
        self._fault("controller_resumed", "resume",
                    f"controller answers again; samples {fault_k0}..{self.k - 1} ran with the safe command "
                    f"({self.safe_action})" + (f"; {note}" if note else ""), publishers)
        self.controller_silent = False

    def _cancel(self, *timers: object) -> None:
        for timer in timers:
            if timer is not None:
                timer.cancel()
                self.destroy_timer(timer)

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
            self.ignored += 1
            self.get_logger().warning(f"unreadable command ignored: {exc}", throttle_duration_sec=1.0)
            return
        if self.finished:  # no run (inactive, or over): never applied
            self.ignored += 1
            return
        if not self._command_trusted():
            return
        phase = self.sup.phase
        started = phase is not WAITING
        if started and sample_time != self.sample_time and not self.finished:
            # Whatever its sample index (a stale one from a controller that started late included).
            self._finish(EXIT_USAGE, f"sample_time mismatch: plant {self.sample_time:g} s, controller "
                         f"{sample_time:g} s; give both nodes the same sample_time")
            return
        if started and u_inputs and len(u_inputs) != self.plant_inputs and not self.finished:
            # A law for another plant (benchmark_baseline's two half-sample commands on a one-input plant).
            self._finish(EXIT_USAGE, f"the controller sends {len(u_inputs)} commands per sample (u_inputs), the plant "
                         f"has {self.plant_inputs} input(s) per sample: benchmark_baseline needs "
                         "plant_model:=hdd_benchmark with benchmark.input_rate_factor:=2")
            return
        if sample != self.k or (phase is not RUNNING and phase is not FAULT_HOLD) or self.finished:
            self.ignored += 1  # never applied twice, never applied early
            if sample < self.k:
                # A (restarted) controller is working through measurements already run with the safe command
                # (in fault hold): stop advancing so that it catches up with the sample we wait on.
                self.sup.stale_command(time.monotonic())
            return
        round_trip_ns = time.perf_counter_ns() - self._t_meas
        if phase is FAULT_HOLD:
            self._leave_fault(self.sup.answered())
        limit = self.command_limit * float(self.values["u_max"])
        if u_inputs:
            bad = next((c for c in (u, *u_inputs) if not (math.isfinite(c) and abs(c) <= limit)), None)
        else:  # the usual one command per sample, without a generator on the loop's critical path
            bad = None if math.isfinite(u) and abs(u) <= limit else u
        if bad is not None:
            self.refused += 1
            self._fault("bad_command", self.safe_action,
                        f"command u = {bad!r} refused (not finite or |u| > {self.command_limit:g} u_max)")
            if self.safe_action == "stop":
                self._finish(EXIT_FAULT_STOP, f"bad command {bad!r} for sample {self.k}")
                return
            u, u_inputs = self._safe_u(), ()
        else:
            self.last_u = u
        self._advance(u, u_inputs, round_trip_ns)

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
            rate = self.k / max(now - self.t_run0, 1e-9)
            code = EXIT_FAULT_COMPLETE if self.fault_events else 0
            p50, p99 = self.round_trip_percentiles()
            self._finish(code, f"run complete: {self.k} samples, {rate:.0f} samples/s, round trip p50 {p50:.0f} us "
                         f"p99 {p99:.0f} us, {self.ignored} commands ignored, {self.refused} refused, "
                         f"{self.fault_events} fault events")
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
        self.get_logger().info(f"sample {self.k}: applied " + ", ".join(f"{n}={v!r}" for n, v in applied.items()))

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
        for timer in (self.watchdog, self.fault_timer, self.untrusted_timer):
            if timer is not None:
                timer.cancel()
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
        """Before exiting, let every reader acknowledge what we published: a lagging recorder would otherwise lose
        the last samples with our writers (seen with 8 loops at once, and in an 85k-sample run ended early whose last
        846 measurements never reached the recorder while state and /clock did). The measurement writer too when
        recording: its acknowledgements can lag those of the recorded-only writers (the controller's come with the
        next heartbeat, ~1.3 s on average). Bounded: a dead reader never acknowledges.

        A reader that leaves counts as having acknowledged: the project's recorder leaves as soon as it holds every
        sample and the fault event of a fault stop (recorder_node), which ends these waits long before the next
        periodic heartbeat (~3 s) would have brought the acknowledgement of the fault event."""
        # The fault writer last: with one message in its history, its acknowledgement comes with its next periodic
        # heartbeat; first it took the whole timeout and left none for the loop writers.
        self.undrained = False
        writers = [self.pub_state, self.pub_clock] + ([self.pub_meas] if self.wait_for_recorder else [])
        if self.controller_silent and self.wait_for_recorder:
            # A dead controller's reader never acknowledges (it stays matched until its lease expires): its bound
            # is spent first, while the recorder takes the last samples, rather than after the others.
            writers.insert(0, writers.pop())
        # The full timeout on a silent controller's measurement reader would only delay the end of the run (3 s of
        # the 3.5 s after a killed controller). The recorder had command_timeout to receive the last measurement.
        bounds = {id(self.pub_meas): SILENT_CONTROLLER_DRAIN} if self.controller_silent else None
        drain((*writers, self.faults), timeout, bounds)


def usage() -> NodeUsage:
    """`--help` of `ros2 run hdd_plant_pkg plant`, generated from parameters.py."""
    program = "ros2 run hdd_plant_pkg plant"
    return NodeUsage(
        program=program, node_name="hdd_plant",
        summary="HDD voice-coil-motor plant (LuGre friction, disturbances, noise). It owns simulated time: per "
                "sample it publishes /clock and y_k, waits for the command answering k, advances the model, "
                "and exits after num_samples samples.",
        parameter_groups=(("plant parameters", parameters.PARAMETERS),
                          ("node parameters", parameters.NODE_PARAMETERS)),
        topics=(TopicUse("pub", topics.CLOCK, "rosgraph_msgs/msg/Clock", "simulated time t_k = k Te"),
                TopicUse("pub", topics.MEASUREMENT, "hdd_interfaces/msg/Measurement", "y_k for the controller"),
                TopicUse("pub", topics.PLANT_STATE, "hdd_interfaces/msg/PlantState", "true state (recorded)"),
                TopicUse("sub", topics.COMMAND, "hdd_interfaces/msg/VcmCommand", "u_k from the controller"),
                TopicUse("pub", FAULT_TOPIC, "hdd_interfaces/msg/FaultEvent", "faults (transient local)")),
        exit_codes=((0, "every sample run, or stopped by SIGINT/SIGTERM (or the lifecycle transition shutdown)"),
                    (EXIT_USAGE, "bad argument or parameter, or sample_time mismatch with the controller"),
                    (EXIT_NO_PEER, "no controller (or recorder) within startup_timeout, also after the controller "
                                   "left the graph mid-run"),
                    (EXIT_FAULT_STOP, "stopped by a fault (safe action stop, or no controller within "
                                      "fault.recovery_timeout)"),
                    (EXIT_FAULT_COMPLETE, "every sample run, but faults happened (safe commands applied)")),
        notes=("Faults and safe actions: docs/faults.md. A controller stopped cleanly (Ctrl-C) leaves the graph: the "
               "plant pauses simulated time at its sample and waits up to startup_timeout for a new controller, "
               "which resumes the run (docs/lifecycle.md).",
               "Lifecycle (autostart:=false, `ros2 lifecycle set /hdd_plant configure`): docs/lifecycle.md."),
        examples=(f"{program} --ros-args -p num_samples:=2000",
                  f"{program} --ros-args --params-file hdd_tools/config/step.yaml"))


def main(args: list[str] | None = None) -> int:
    return run_node("hdd_plant", PlantNode, args, usage=usage(), exit_process=True)


if __name__ == "__main__":
    sys.exit(main())
