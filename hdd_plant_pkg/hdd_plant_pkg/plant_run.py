"""One run of the plant node, without ROS: which command is applied, what a fault or a look at the commanders
leads to, and the order of the drain on exit (docs/faults.md).

The phases and their timeouts are hdd_plant_pkg.supervisor's; this module keeps the run's counters (commands
ignored and refused, fault events, the last good command) and judges each command. The node feeds it what it
decoded, the wall time and what it saw on the graph; the answer is a verdict (a command) or a list of effects
(Fault, Finish, Advance, StartHold, StopHold, Resend, Log) that the node carries out in order.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from hdd_common import topics
from hdd_common.commander_guard import NAMING_TIMEOUT, RESTART_NAMING_TIMEOUT, TRUSTED, Publisher, Verdict
from hdd_common.loop_supervision import (EXIT_FAULT_COMPLETE, EXIT_FAULT_STOP, EXIT_NO_PEER, REFUSE, STOP,
                                         trusted_left, untrusted_action)

from hdd_plant_pkg import run_messages as say
from hdd_plant_pkg.supervisor import (ADVANCE, FAULT_HOLD, LOG_WAITING, RECOVERY_TIMEOUT, RESUME, RUNNING,
                                      STARTUP_TIMEOUT, WAITING, Phase, PlantSupervisor)

# What a command for sample k leads to (PlantRun.judge_order).
APPLY = "apply"  # the command for the sample we wait on: apply it (unless refused by bad_command)
IGNORE = "ignore"  # not the sample we wait on, or not now: never applied twice, never applied early
STALE = "stale"  # ignored, for a sample already run: a (restarted) controller is catching up
SAMPLE_TIME_MISMATCH = "sample_time_mismatch"  # the controller runs another sample time: stop, exit 2
INPUTS_MISMATCH = "inputs_mismatch"  # a law for another plant (commands per sample): stop, exit 2

# The holds a fault runs, one sample per fault.step_period (StartHold, StopHold, PlantRun.hold_tick).
FAULT_STEPS = "fault"  # command timeout: the safe command
UNTRUSTED_STEPS = "untrusted"  # an untrusted commander (hold): the last command applied before it


@dataclass(frozen=True)
class Fault:
    """Report a fault event; ``harmless``: no sample was affected (the run's exit code stays 0)."""

    kind: str
    action: str
    detail: str
    publishers: list[str] | None = None
    harmless: bool = False


@dataclass(frozen=True)
class Finish:
    """End the run with ``code``, logging ``text``."""

    code: int
    text: str


@dataclass(frozen=True)
class Advance:
    """Advance one sample with ``u`` held (a hold's step)."""

    u: float


@dataclass(frozen=True)
class StartHold:
    which: str


@dataclass(frozen=True)
class StopHold:
    which: str


@dataclass(frozen=True)
class Resend:
    """Send the measurement of the sample waited on again (a new controller's law starts there)."""


@dataclass(frozen=True)
class Log:
    text: str


Effect = Fault | Finish | Advance | StartHold | StopHold | Resend | Log

# What a look at the commanders leads to (commanders_look).
CONTROLLER_LEFT = "controller_left"  # the trusted controller left the graph: pause simulated time
ACCEPT_RESTART = "accept_restart"  # the newcomer is taken as the silent trusted controller's restart


@dataclass
class PlantRun:
    """The counters and settings one run's commands are judged with (made by each activate)."""

    sample_time: float
    plant_inputs: int  # commands per sample the plant takes (u_inputs)
    safe_action: str  # fault.safe_action: hold, zero or stop
    limit: float  # |u| above this is refused: fault.command_limit * u_max

    def __post_init__(self) -> None:
        self.ignored = 0  # stale, duplicated or out-of-order commands
        self.refused = 0  # non-finite or far out-of-range commands (the safe action is applied instead)
        self.fault_events = 0  # of the events that affected a sample (the exit code of a complete run)
        self.last_u = 0.0  # last good command applied (the "hold" safe action)
        self.controller_silent = False  # in fault for want of commands: its reader will not acknowledge anything
        self.replacement: tuple[str, list[str]] | None = None  # an accepted restart, told by controller_resumed

    def judge_order(self, k: int, phase: Phase, sample: int, sample_time: float, u_inputs: tuple[float, ...]) -> str:
        """A command for ``sample`` with the controller's ``sample_time``, while the plant waits on sample ``k``."""
        started = phase is not WAITING
        if started and sample_time != self.sample_time:
            return SAMPLE_TIME_MISMATCH  # whatever its sample index (a stale one from a late controller included)
        if started and u_inputs and len(u_inputs) != self.plant_inputs:
            return INPUTS_MISMATCH  # benchmark_baseline's two half-sample commands on a one-input plant
        if sample != k or (phase is not RUNNING and phase is not FAULT_HOLD):
            self.ignored += 1
            return STALE if sample < k else IGNORE
        return APPLY

    def bad_command(self, u: float, u_inputs: tuple[float, ...]) -> float | None:
        """The first refused command of a sample (not finite, or beyond the limit), None when it is applied."""
        limit = self.limit
        if u_inputs:
            bad = next((c for c in (u, *u_inputs) if not (math.isfinite(c) and abs(c) <= limit)), None)
        else:  # the usual one command per sample, without a generator on the loop's critical path
            bad = None if math.isfinite(u) and abs(u) <= limit else u
        if bad is None:
            self.last_u = u
        else:
            self.refused += 1
        return bad

    def safe_u(self) -> float:
        return self.last_u if self.safe_action == "hold" else 0.0

    def end_code(self) -> int:
        """Exit code of a complete run: EXIT_FAULT_COMPLETE when faults affected samples."""
        return EXIT_FAULT_COMPLETE if self.fault_events else 0

    # --- faults: each returns the effects, in order
    def command_timeout(self, sup: PlantSupervisor, now: float, k: int) -> list[Effect]:
        """No command for sample k within command_timeout: the safe action (stop, or a fault hold)."""
        self.controller_silent = True
        detail = say.command_timeout(k, sup.command_timeout)
        if self.safe_action == STOP:
            return [Fault("command_timeout", self.safe_action, detail), Finish(EXIT_FAULT_STOP, detail)]
        sup.enter_fault(now, k)
        return [Fault("command_timeout", self.safe_action, detail), StartHold(FAULT_STEPS)]

    def hold_tick(self, sup: PlantSupervisor, which: str, now: float) -> list[Effect]:
        """One step of a hold: a sample advanced with the safe (or held) command, or the stop after
        fault.recovery_timeout."""
        if which == FAULT_STEPS:
            step, u, why = sup.fault_look(now), self.safe_u(), say.fault_hold_why(sup.fault_k0)
        else:
            step, u, why = sup.untrusted_look(now), sup.held_u, say.untrusted_hold_why(sup.untrusted_k0)
        if step == RECOVERY_TIMEOUT:
            detail = say.recovery_timeout(why, sup.recovery_timeout)
            return [Fault("recovery_timeout", "stop", detail), Finish(EXIT_FAULT_STOP, detail)]
        return [Advance(u)] if step == ADVANCE else []

    def answered_in_fault(self, sup: PlantSupervisor, k: int) -> list[Effect]:
        """The command for sample k came in fault hold: back to running (an accepted restart is told here)."""
        fault_k0 = sup.answered() or 0  # (an int in fault hold)
        self.controller_silent = False
        note, publishers = self.replacement or ("", [])
        self.replacement = None
        return [StopHold(FAULT_STEPS), Fault("controller_resumed", "resume",
                                             say.controller_resumed(fault_k0, k, self.safe_action, note), publishers)]

    def untrusted(self, sup: PlantSupervisor, verdict: Verdict, now: float, k: int, bus_fed: bool,
                  commander_action: str) -> list[Effect]:
        """A second or replaced commander: refused (composed), the run stopped, or every command refused while the
        last applied one is held (fault.commander_action)."""
        detail = verdict.detail(topics.COMMAND)
        action = untrusted_action(bus_fed, commander_action)
        if action == REFUSE:
            return [Fault(verdict.kind, action, say.untrusted_refused(detail), verdict.publishers(), harmless=True)]
        if action == STOP:
            return [Fault(verdict.kind, action, detail, verdict.publishers()),
                    Finish(EXIT_FAULT_STOP, f"{detail}; stopped (fault.commander_action = stop)")]
        start: list[Effect] = [StartHold(UNTRUSTED_STEPS)] if sup.distrust(now, k, self.last_u) else []
        return start + [Fault(verdict.kind, action, say.untrusted_held(detail, sup.held_u), verdict.publishers())]

    def trusted_again(self, sup: PlantSupervisor, verdict: Verdict, k: int) -> list[Effect]:
        """The trusted commander alone again: the hold ends; running, a fresh sample to answer."""
        effects: list[Effect] = [StopHold(UNTRUSTED_STEPS),
                                 Fault("publisher_trusted", "resume", say.trusted_again(verdict, sup, k),
                                       verdict.publishers())]
        if sup.trust_again():
            effects.append(Advance(sup.held_u))  # sample k was answered (and refused) already
        return effects

    def controller_left(self, sup: PlantSupervisor, now: float, k: int, left: list[str]) -> list[Effect]:
        """The trusted controller (labelled ``left``) left the graph: simulated time pauses at sample k."""
        fault_k0 = sup.controller_left(now, k)
        self.controller_silent = False
        return [StopHold(FAULT_STEPS), StopHold(UNTRUSTED_STEPS),
                Fault("controller_left", "wait", say.controller_left(k, fault_k0, self.safe_action,
                                                                     sup.startup_timeout), left)]

    def paused_look(self, sup: PlantSupervisor, now: float, ready: bool, k: int, wait_for_recorder: bool,
                    trusted: Publisher | None) -> list[Effect]:
        """Paused: a new controller (``trusted``, once the guard trusts one) matched both ways resumes the run at
        sample k; none within startup_timeout stops it."""
        paused_at, paused_for = sup.left_k, 0.0 if sup.left_since is None else now - sup.left_since
        step = sup.paused_look(now, ready)
        if step == RESUME:
            return [Fault("controller_resumed", "resume", say.new_controller(k, paused_at, paused_for),
                          [trusted.label()] if trusted is not None else [],
                          harmless=True), Resend()]
        if step == STARTUP_TIMEOUT:
            return [Finish(EXIT_NO_PEER, say.no_new_controller(sup.startup_timeout, paused_at))]
        if step == LOG_WAITING:
            return [Log(say.waiting(sup, now, k, sup.startup_timeout, wait_for_recorder))]
        return []


def naming_timeout(sup: PlantSupervisor, accept_restarted: bool, trusted: object) -> float:
    """How long a look waits for the graph to name a new fault's publishers: longer while the trusted commander is
    silent (fault hold), when the newcomer may be its restart (commander_guard.RESTART_NAMING_TIMEOUT)."""
    restart = sup.in_fault and accept_restarted and trusted is not None
    return RESTART_NAMING_TIMEOUT if restart else NAMING_TIMEOUT


def commanders_look(verdict: Verdict, sup: PlantSupervisor, accept_restarted: bool, bus_fed: bool, matched: int,
                    measurement_rogue: Callable[[], bool]) -> str:
    """What a settled look at the commanders asks before it is reported: CONTROLLER_LEFT, ACCEPT_RESTART or ''
    (``measurement_rogue`` lists the graph: only asked when the rest says the controller left).

    A trusted controller that left the graph (a clean stop) pauses the run, unless another publisher of
    /hdd/measurement is there: the controller stopped on it (fault.plant_action = stop), a fault, not a pause. A
    newcomer alone while the trusted commander has been silent for command_timeout is taken as its restart."""
    if (accept_restarted and sup.started and not sup.paused and trusted_left(verdict, matched, bus_fed)
            and not measurement_rogue()):
        return CONTROLLER_LEFT
    if (verdict.fault and verdict.trusted is not None and sup.in_fault and accept_restarted
            and len(verdict.others) == 1 and not verdict.unlisted):
        return ACCEPT_RESTART
    return ""


def trusted_again(verdict: Verdict, sup: PlantSupervisor) -> bool:
    """The trusted commander alone again after an untrusted spell."""
    return verdict.kind == TRUSTED and sup.untrusted


def commanders_allow_start(sup: PlantSupervisor, bus_fed: bool, trusted: object) -> bool:
    """Composed, the commander is the in-process controller whatever else is on the graph; otherwise it is trusted
    and nothing untrusted is there."""
    return bus_fed or (not sup.untrusted and trusted is not None)


# s: drain bound of the measurement writer once the controller is silent: a dead reader never acknowledges
SILENT_CONTROLLER_DRAIN = 0.3


def drain_plan(state: object, clock: object, measurement: object, controller_silent: bool,
               wait_for_recorder: bool) -> tuple[list, dict[int, float] | None]:
    """The plant's loop writers in the order of the drain on exit, and their own bounds (id -> s), for
    hdd_common.ros.fault_reporter.drain; the fault writer goes after them.

    Before exiting, every reader is let acknowledge what we published: a lagging recorder would otherwise lose the
    last samples with our writers (seen with 8 loops at once, and in a long run ended early whose last measurements
    never reached the recorder while state and /clock did). The measurement writer too when recording: its
    acknowledgements can lag those of the recorded-only writers (the controller's come with the next heartbeat,
    ~1.3 s on average). A reader that leaves counts as having acknowledged: the project's recorder leaves as soon as
    it holds every sample and the fault event of a fault stop (recorder_node). The fault writer is last: with one
    message in its history, its acknowledgement comes with its next periodic heartbeat; first, it took the whole
    timeout and left none for the loop writers.

    A silent controller's reader never acknowledges (it stays matched until its lease expires): its bound is spent
    first, while the recorder takes the last samples, and is SILENT_CONTROLLER_DRAIN, since the full timeout would
    only delay the end of the run (the recorder had command_timeout to receive the last measurement)."""
    order = [state, clock] + ([measurement] if wait_for_recorder else [])
    if controller_silent and wait_for_recorder:
        order.insert(0, order.pop())
    return order, ({id(measurement): SILENT_CONTROLLER_DRAIN} if controller_silent else None)
