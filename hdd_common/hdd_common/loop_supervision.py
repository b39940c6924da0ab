"""What plant and controller share to supervise the loop, without ROS: exit codes, the fault topic's settings, the
`autostart` parameter, the binding of a node to the one publisher of its input topic it trusts, what a node does
about an untrusted one, and the log line of a run-time parameter change.

The ROS side (hdd_common.ros.fault_reporter: the FaultEvent writer, its QoS and the drain on exit; hdd_common.ros.managed_node:
the lifecycle transitions) reads its settings from here, so both nodes use the same ones.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from hdd_common import topics
from hdd_common.commander_guard import (ABSENT, NAMING_TIMEOUT, TRUSTED, Publisher, PublisherGuard, Verdict,
                                        settle_names)
from hdd_common.param_spec import ParamSpec

EXIT_OK = 0  # every sample run (plant), or stopped by SIGINT/SIGTERM
EXIT_USAGE = 2  # bad argument or parameter, or a mismatch found at start-up (hdd_common.node_cli)
EXIT_NO_PEER = 3  # the plant: no controller (or recorder) within startup_timeout
EXIT_FAULT_STOP = 4  # stopped by a fault (safe action stop, no controller within fault.recovery_timeout, a rogue)
EXIT_FAULT_COMPLETE = 5  # every sample run, but faults happened (safe commands applied on some samples)

FAULT_TOPIC = topics.FAULT
# Reliable and transient local, deep: a recorder or tool that subscribes late still gets every fault event.
FAULT_DEPTH = 1000
DRAIN_TIMEOUT = 3.0  # s: bound of the wait for the readers' acknowledgements before a node exits (a dead reader never)

AUTOSTART = ParamSpec(
    "autostart", True, "configure and activate at start-up (what `ros2 run` does); false: stay unconfigured for a "
    "manager, which drives `ros2 lifecycle set <node> configure|activate|deactivate|cleanup|shutdown` "
    "(docs/lifecycle.md)", read_only=True)


@dataclass
class TrustBinding:
    """The trusted publisher of one input topic, as a node looks at it over a run (commander_guard's rules).

    ``look(matched)`` lists the graph and judges it (the node's ``get_publishers_info_by_topic`` and the writers its
    reader matched); a node asks ``needs_look(matched)`` per message (cheap) and ``judge`` when it says yes. A
    situation is reported once (``is_new``)."""

    guard: PublisherGuard = field(default_factory=PublisherGuard)
    matched: int = -1  # writers our reader had matched at the last look
    unsettled: bool = False  # a matched writer the graph did not list yet: look again at every message
    last: tuple | None = None  # key of the last situation reported

    def needs_look(self, matched: int) -> bool:
        return matched != self.matched or self.unsettled

    def check(self, listed: Iterable[Publisher], matched: int | None) -> Verdict:
        if matched is not None:
            self.matched = matched
        return self.guard.check(listed, matched)

    def settle(self, verdict: Verdict, look: Callable[[], Verdict], timeout: float = NAMING_TIMEOUT) -> Verdict:
        """A new fault whose publishers are not all named yet: look again until they are (commander_guard)."""
        if verdict.fault and not verdict.fully_named and verdict.key() != self.last:
            named = settle_names(look, timeout)
            verdict = named if named.key() == verdict.key() else verdict
        self.unsettled = verdict.unlisted > 0
        return verdict

    def is_new(self, verdict: Verdict) -> bool:
        """First time this situation is seen (then it is reported)."""
        if verdict.key() == self.last:
            return False
        self.last = verdict.key()
        return True

    @property
    def trusted(self) -> Publisher | None:
        return self.guard.trusted

    def release(self) -> None:
        """Forget the trusted publisher (it left the graph): the next one seen alone is trusted, as at start-up."""
        self.guard = PublisherGuard()
        self.matched, self.unsettled, self.last = -1, False, None


def trusted_again(verdict: Verdict) -> bool:
    return verdict.kind == TRUSTED


def trusted_left(verdict: Verdict, matched: int, bus_fed: bool) -> bool:
    """The trusted publisher left the graph: nobody listed, none of our reader's writers matched (a clean exit leaves
    at once; a killed one stays listed until its DDS lease ends). Composed, the graph says nothing of the bus."""
    return verdict.kind == ABSENT and verdict.trusted is not None and not bus_fed and matched == 0


# What a node does about an untrusted publisher of its input (docs/security.md).
REFUSE = "refuse"  # composed: no outside publisher reaches the node; reported, nothing to do
STOP = "stop"  # the run (plant) or the process (controller) stops, exit code EXIT_FAULT_STOP
HOLD = "hold"  # every message refused, the last command held, until the trusted publisher is alone again


def untrusted_action(bus_fed: bool, configured: str) -> str:
    """REFUSE, STOP or HOLD; ``configured``: the node's fault.commander_action / fault.plant_action."""
    if bus_fed:
        return REFUSE
    return STOP if configured == STOP else HOLD


def applied_text(k: int, changes: dict[str, object]) -> str:
    """The log line of run-time parameter changes applied at sample ``k``."""
    return f"sample {k}: applied " + ", ".join(f"{n}={v!r}" for n, v in changes.items())
