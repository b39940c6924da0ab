"""One run of the plant node, without ROS: which command is applied, what the trusted commander's looks lead to,
what each fault event and log line says, and the order of the drain on exit.

The phases and their timeouts are hdd_plant_pkg.supervisor's; this module keeps the run's counters (commands
ignored and refused, fault events, the last good command) and judges each command (docs/faults.md). The node feeds
it what it decoded and what it saw on the graph, and publishes or acts on the answer.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from hdd_common.commander_guard import NAMING_TIMEOUT, RESTART_NAMING_TIMEOUT, TRUSTED, Verdict
from hdd_common.loop_supervision import EXIT_FAULT_COMPLETE, trusted_left

from hdd_plant_pkg.supervisor import FAULT_HOLD, RUNNING, WAITING, Phase, PlantSupervisor

# What a command for sample k leads to (PlantRun.judge_order).
APPLY = "apply"  # the command for the sample we wait on: apply it (unless refused by bad_command)
IGNORE = "ignore"  # not the sample we wait on, or not now: never applied twice, never applied early
STALE = "stale"  # ignored, for a sample already run: a (restarted) controller is catching up
SAMPLE_TIME_MISMATCH = "sample_time_mismatch"  # the controller runs another sample time: stop, exit 2
INPUTS_MISMATCH = "inputs_mismatch"  # a law for another plant (commands per sample): stop, exit 2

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

    def leave_fault(self) -> tuple[str, list[str]]:
        """The controller answers again: (the note of an accepted restart, the publishers it names)."""
        self.controller_silent = False
        note, publishers = self.replacement or ("", [])
        self.replacement = None
        return note, publishers

    def end_code(self) -> int:
        """Exit code of a complete run: EXIT_FAULT_COMPLETE when faults affected samples."""
        return EXIT_FAULT_COMPLETE if self.fault_events else 0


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
