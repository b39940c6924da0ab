"""When the plant node advances, waits, holds or stops: its fault handling as a state machine, without ROS.

Phases (docs/faults.md, docs/lifecycle.md):

- ``WAITING``: before sample 0, until the peers are matched on two looks in a row (50 ms apart), the commander is
  trusted and fault.discovery_wait has passed since the node joined the domain; else ``DONE`` after startup_timeout.
- ``RUNNING``: lock-step. No command for command_timeout: ``FAULT_HOLD`` (but not before sample 0 is answered: the
  start-up handshake waits startup_timeout, then ``DONE``).
- ``FAULT_HOLD``: one sample advanced with the safe command per fault.step_period; a command for the current sample
  returns to ``RUNNING``; a stale one (a restarted controller catching up) pauses the steps for command_timeout; none
  for fault.recovery_timeout: ``DONE``.
- ``UNTRUSTED_HOLD``: a second or replaced commander (fault.commander_action = hold): every command refused, the
  last applied one held one sample per step, until the trusted commander is alone (``RUNNING``) or for
  fault.recovery_timeout (``DONE``). Untrusted before sample 0 or while in fault hold, the phase stays what it is
  and ``untrusted`` says why commands are refused.
- ``PAUSED``: the trusted controller left the graph (stopped cleanly): simulated time stops at sample k until a new
  controller is matched on two looks (``RUNNING``: measurement k is sent again), or startup_timeout (``DONE``).
- ``DONE``: the run is over; the node reports the exit code.

The node feeds wall times and what it saw on the graph; the supervisor answers what to do next (a Step name), and
keeps the times and samples the fault events name.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Phase(str, Enum):
    WAITING = "waiting"
    RUNNING = "running"
    FAULT_HOLD = "fault_hold"
    UNTRUSTED_HOLD = "untrusted_hold"
    PAUSED = "paused"
    DONE = "done"


WAITING, RUNNING, FAULT_HOLD = Phase.WAITING, Phase.RUNNING, Phase.FAULT_HOLD  # (the node's hot path compares these)

ALLOWED = {
    Phase.WAITING: {Phase.RUNNING, Phase.DONE},
    Phase.RUNNING: {Phase.FAULT_HOLD, Phase.UNTRUSTED_HOLD, Phase.PAUSED, Phase.DONE},
    Phase.FAULT_HOLD: {Phase.RUNNING, Phase.PAUSED, Phase.DONE},
    Phase.UNTRUSTED_HOLD: {Phase.RUNNING, Phase.PAUSED, Phase.DONE},
    Phase.PAUSED: {Phase.RUNNING, Phase.DONE},
    Phase.DONE: set(),
}

# What a look (tick) asks the node to do.
NOTHING = ""
START = "start"  # publish sample 0
RESUME = "resume"  # a new controller after PAUSED: publish measurement k again
LOG_WAITING = "log_waiting"  # say again what we wait for
STARTUP_TIMEOUT = "startup_timeout"  # no controller (or recorder) in time: stop, exit 3
HANDSHAKE_TIMEOUT = "handshake_timeout"  # sample 0 not answered in startup_timeout: stop, exit 3
COMMAND_TIMEOUT = "command_timeout"  # the controller is silent: apply the safe action
ADVANCE = "advance"  # advance one sample with the safe (or held) command
RECOVERY_TIMEOUT = "recovery_timeout"  # in hold for too long: stop, exit 4

WAITING_LOG_PERIOD = 5.0  # s: how often a plant waiting for its peers says so
READY_LOOKS = 2  # matched on our side does not mean matched on the peer's: ready on two looks in a row


class TransitionError(RuntimeError):
    """A phase change the machine does not allow (a bug in the node)."""


@dataclass
class PlantSupervisor:
    command_timeout: float
    startup_timeout: float
    recovery_timeout: float
    discovery_wait: float  # multi-process: from t_joined, how long to look for rogue commanders before sample 0
    t_joined: float  # wall time the node joined the domain
    bus_fed: bool = False  # composed: no outside commander reaches the plant, nothing to wait for

    def __post_init__(self) -> None:
        self.phase = Phase.WAITING
        self.t_wait = 0.0  # wall time of the last progress (start of the wait, last sample advanced)
        self.next_log = 0.0
        self.ready_looks = 0
        self.fault_since: float | None = None  # FAULT_HOLD: since when (pushed on while a controller catches up)
        self.fault_k0 = 0  # first sample advanced without the controller
        self.paused_until = 0.0  # FAULT_HOLD: steps wait until then for a catching-up controller
        self.untrusted_since: float | None = None  # commands refused since (a rogue); None = trusted
        self.untrusted_k0 = 0
        self.held_u = 0.0  # command held while untrusted
        self.untrusted_refused = 0
        self.left_since: float | None = None  # PAUSED: since when
        self.left_k = 0

    # --- phases
    def _to(self, phase: Phase) -> None:
        if phase is not self.phase and phase not in ALLOWED[self.phase]:
            raise TransitionError(f"{self.phase.value} -> {phase.value}")
        self.phase = phase

    @property
    def started(self) -> bool:
        return self.phase is not Phase.WAITING

    @property
    def done(self) -> bool:
        return self.phase is Phase.DONE

    @property
    def in_fault(self) -> bool:
        return self.phase is Phase.FAULT_HOLD

    @property
    def paused(self) -> bool:
        return self.phase is Phase.PAUSED

    @property
    def untrusted(self) -> bool:
        return self.untrusted_since is not None

    def finish(self) -> None:
        self._to(Phase.DONE)

    # --- WAITING
    def begin(self, now: float) -> None:
        """An activation: wait for the peers from now on."""
        self.__post_init__()
        self.t_wait = now
        self.next_log = now + WAITING_LOG_PERIOD

    def discovery_waited(self, now: float) -> bool:
        return self.bus_fed or now - self.t_joined >= self.discovery_wait

    def waiting_look(self, now: float, ready: bool) -> str:
        """A look before sample 0; ``ready``: peers matched and the commander trusted (discovery_waited apart)."""
        ready = ready and not self.untrusted and self.discovery_waited(now)
        return self._look_for_peers(now, ready, self.t_wait, START)

    def _look_for_peers(self, now: float, ready: bool, since: float | None, found: str) -> str:
        """READY_LOOKS ready looks in a row run the loop (``found``); startup_timeout s after ``since`` without
        them, STARTUP_TIMEOUT; otherwise a waiting log line when one is due."""
        self.ready_looks = self.ready_looks + 1 if ready else 0
        if ready and self.ready_looks >= READY_LOOKS:
            self._to(Phase.RUNNING)
            self.t_wait = now
            return found
        if since is not None and now - since > self.startup_timeout:
            return STARTUP_TIMEOUT
        return self._log_due(now)

    def _log_due(self, now: float) -> str:
        if now >= self.next_log:
            self.next_log = now + WAITING_LOG_PERIOD
            return LOG_WAITING
        return NOTHING

    # --- RUNNING
    def running_look(self, now: float, k: int) -> str:
        if self.phase is not Phase.RUNNING or now - self.t_wait <= self.command_timeout:
            return NOTHING
        if k == 0:
            # Start-up handshake: no sample is advanced, not even in fault hold, before the controller's answer to
            # sample 0 (which carries its sample_time) has been checked; a slow start is no fault.
            return HANDSHAKE_TIMEOUT if now - self.t_wait > self.startup_timeout else NOTHING
        return COMMAND_TIMEOUT

    def advanced(self, now: float) -> None:
        """A sample was advanced (with a command or in a hold): the command timeout counts from here."""
        self.t_wait = now

    # --- FAULT_HOLD
    def enter_fault(self, now: float, k: int) -> None:
        self._to(Phase.FAULT_HOLD)
        self.fault_since, self.fault_k0 = now, k

    def fault_look(self, now: float) -> str:
        if self.phase is not Phase.FAULT_HOLD:
            return NOTHING
        if now < self.paused_until:
            self.fault_since = max(self.fault_since, now - self.recovery_timeout / 2)  # a controller is there
            return NOTHING
        if now - self.fault_since > self.recovery_timeout:
            return RECOVERY_TIMEOUT
        return ADVANCE

    def stale_command(self, now: float) -> None:
        """A command for a sample already run with the safe command: a (restarted) controller is catching up."""
        if self.phase is Phase.FAULT_HOLD:
            self.paused_until = now + self.command_timeout

    def answered(self) -> int | None:
        """The command for the current sample arrived; in fault hold, back to RUNNING: returns fault_k0."""
        if self.phase is not Phase.FAULT_HOLD:
            return None
        self._to(Phase.RUNNING)
        self.fault_since = None
        return self.fault_k0

    # --- UNTRUSTED_HOLD
    def distrust(self, now: float, k: int, last_u: float) -> bool:
        """Commands can no longer be trusted; True when a hold starts (its steps are to be timed)."""
        if self.untrusted:
            return False
        self.untrusted_since, self.untrusted_k0, self.held_u, self.untrusted_refused = now, k, last_u, 0
        if self.phase is Phase.RUNNING:
            self._to(Phase.UNTRUSTED_HOLD)
            return True
        return False

    def refused_untrusted(self) -> None:
        self.untrusted_refused += 1

    def untrusted_look(self, now: float) -> str:
        if self.phase is not Phase.UNTRUSTED_HOLD:
            return NOTHING  # (in command-timeout fault its own steps run; they never leave it while untrusted)
        if now - self.untrusted_since > self.recovery_timeout:
            return RECOVERY_TIMEOUT
        return ADVANCE

    def trust_again(self) -> bool:
        """The trusted commander is alone again; True when the loop runs on from here (a fresh sample to answer)."""
        self.untrusted_since = None
        if self.phase is Phase.UNTRUSTED_HOLD:
            self._to(Phase.RUNNING)
            return True
        return False

    # --- PAUSED
    def controller_left(self, now: float, k: int) -> int | None:
        """The trusted controller left the graph; returns fault_k0 when it left during a fault hold."""
        was_fault = self.fault_k0 if self.phase is Phase.FAULT_HOLD else None
        self._to(Phase.PAUSED)
        self.fault_since = self.untrusted_since = None  # (whoever was there left too)
        self.left_since, self.left_k = now, k
        self.ready_looks = 0
        self.next_log = now + WAITING_LOG_PERIOD
        return was_fault

    def paused_look(self, now: float, ready: bool) -> str:
        if self.phase is not Phase.PAUSED:
            return NOTHING
        return self._look_for_peers(now, ready and not self.untrusted, self.left_since, RESUME)
