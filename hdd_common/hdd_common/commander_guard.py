"""Who may publish on a loop topic the node listens to: the first publisher seen alone, and no one else.

The plant trusts one commander on /hdd/command and the controller one plant on /hdd/measurement. DDS delivers any
matched writer's samples to the reader, and rclpy 7.1 does not say which writer sent a message (its message info
has source/received timestamps and sequence numbers, no publisher GID), so a node cannot refuse one publisher's
messages and keep another's: once a second publisher is there, every message on the topic is untrusted. This
module only decides; the nodes feed it the graph (``get_publishers_info_by_topic``: node, namespace, GID) and the
number of writers their reader has matched, and apply the action.

Rules (``PublisherGuard.check``):
- none trusted yet: one listed publisher alone becomes the trusted one; two or more (listed or matched) are
  ``several_publishers`` (a fault: which one is real cannot be told);
- trusted one alone: ``trusted``; trusted one plus any other (listed, or matched but not yet listed): fault
  ``second_publisher``; another one without the trusted one: fault ``publisher_replaced``; nobody: ``absent``
  (silence is the command timeout's business, not a rogue);
- ``accept(p)`` makes ``p`` the trusted publisher and retires the old one (a restarted controller): a retired GID
  still listed (a killed process stays in the graph until its DDS lease ends, 20 s here) is neither trusted nor
  counted as a rogue.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

TRUSTED = "trusted"
ABSENT = "absent"
SEVERAL = "several_publishers"
SECOND = "second_publisher"
REPLACED = "publisher_replaced"
FAULT_KINDS = (SEVERAL, SECOND, REPLACED)
UNKNOWN_NAME = "_NODE_NAME_UNKNOWN_"  # what rmw lists until the writer's node is announced (ros_discovery_info)
NAMING_TIMEOUT = 1.0  # s: how long a node waits, after a detection, for the graph to name every publisher
# s: the same while the trusted publisher has been silent (in command-timeout fault, the loop on its safe command):
# a restarted controller is only accepted once listed, and one run saw its writer matched but unlisted for over 1 s.
RESTART_NAMING_TIMEOUT = 5.0


@dataclass(frozen=True)
class Publisher:
    """One publisher of the topic as the graph lists it."""

    node: str
    namespace: str
    gid: str  # hex bytes joined by '.', as ros2 topic info prints them

    @property
    def named(self) -> bool:
        return self.node != UNKNOWN_NAME

    def label(self) -> str:
        """``/ns/node gid=01.0f...``, what a fault event names."""
        ns = self.namespace.rstrip("/")
        return f"{ns}/{self.node} gid={self.gid}"


def gid_text(gid: Sequence[int]) -> str:
    """A GID (list of byte values) as text, e.g. ``01.0f.78.fd``."""
    return ".".join(f"{b:02x}" for b in gid)


def publishers_of(infos: Iterable[Any]) -> list[Publisher]:
    """Publishers from what rclpy's ``get_publishers_info_by_topic`` returns (node_name, node_namespace,
    endpoint_gid attributes)."""
    return [Publisher(i.node_name, i.node_namespace, gid_text(i.endpoint_gid)) for i in infos]


@dataclass(frozen=True)
class Verdict:
    """What the guard made of one look at the topic."""

    kind: str  # TRUSTED, ABSENT or one of FAULT_KINDS
    trusted: Publisher | None
    others: tuple[Publisher, ...] = ()
    unlisted: int = 0  # writers matched by our reader that the graph does not list yet

    @property
    def fault(self) -> bool:
        return self.kind in FAULT_KINDS

    def publishers(self) -> list[str]:
        """Labels of every publisher concerned, the trusted one first."""
        named = ([self.trusted.label()] if self.trusted is not None else []) + [p.label() for p in self.others]
        return named + [f"unlisted writer ({i + 1} of {self.unlisted}, matched but not yet in the graph)"
                        for i in range(self.unlisted)]

    def detail(self, topic: str) -> str:
        """One line for the log and the fault event."""
        trusted = self.trusted.label() if self.trusted is not None else "none"
        others = ", ".join(self.publishers()[1 if self.trusted is not None else 0:]) or "none"
        what = {SEVERAL: f"several publishers on {topic} before any was trusted",
                SECOND: f"a second publisher on {topic}",
                REPLACED: f"the trusted publisher of {topic} was replaced",
                TRUSTED: f"only the trusted publisher on {topic}",
                ABSENT: f"no publisher on {topic}"}[self.kind]
        return f"{what}: trusted {trusted}; others {others}"

    @property
    def fully_named(self) -> bool:
        """Every publisher concerned is listed with its node name."""
        trusted_named = self.trusted is None or self.trusted.named
        return trusted_named and not self.unlisted and all(p.named for p in self.others)

    def key(self) -> tuple:
        """Equal for two verdicts about the same situation, by GID (a node reports each situation once)."""
        gid = self.trusted.gid if self.trusted is not None else None
        return (self.kind, gid, tuple(p.gid for p in self.others), self.unlisted)


def settle_names(look: Callable[[], Verdict], timeout: float = NAMING_TIMEOUT,
                 sleep: Callable[[float], None] = time.sleep,
                 clock: Callable[[], float] = time.monotonic) -> Verdict:
    """Look again (``look`` lists the graph and judges it) until the fault names every publisher, or ``timeout``.

    A new writer is matched (and detected) before its node's name reaches the graph (tens of ms here); the action
    is already taken, so waiting costs nothing but lets the fault event name the rogue. Returns the last verdict
    (which may be another situation: the rogue left meanwhile, or a third one came)."""
    deadline = clock() + timeout
    verdict = look()
    while verdict.fault and not verdict.fully_named and clock() < deadline:
        sleep(0.01)
        verdict = look()
    return verdict


@dataclass
class PublisherGuard:
    """Trust state of one topic (see the module docstring for the rules)."""

    trusted: Publisher | None = None
    retired: set[str] = field(default_factory=set)  # GIDs of publishers trusted before an accepted replacement

    def check(self, listed: Iterable[Publisher], matched: int | None = None) -> Verdict:
        """Judge the publishers the graph lists now (and, if known, how many writers our reader has matched).

        The first call that sees exactly one publisher (and no unlisted writer) makes it the trusted one."""
        unique: dict[str, Publisher] = {}
        for p in listed:
            unique.setdefault(p.gid, p)
        live = [p for g, p in unique.items() if g not in self.retired]
        unlisted = max(0, matched - len(unique)) if matched is not None else 0
        if self.trusted is None:
            if len(live) + unlisted >= 2:
                return Verdict(SEVERAL, None, tuple(live), unlisted)
            if live:
                self.trusted = live[0]
                return Verdict(TRUSTED, self.trusted)
            return Verdict(ABSENT, None, (), unlisted)  # one writer not listed yet: look again
        if not self.trusted.named and self.trusted.gid in unique and unique[self.trusted.gid].named:
            self.trusted = unique[self.trusted.gid]  # trusted before the graph knew its node's name
        others = tuple(p for p in live if p.gid != self.trusted.gid)
        present = len(others) < len(live)
        if present:
            return Verdict(SECOND if others or unlisted else TRUSTED, self.trusted, others, unlisted)
        if others or unlisted:  # (a retired one alone is as good as nobody)
            return Verdict(REPLACED, self.trusted, others, unlisted)
        return Verdict(ABSENT, self.trusted)

    def accept(self, publisher: Publisher) -> None:
        """Trust ``publisher`` from now on; the one trusted until now is retired."""
        if self.trusted is not None and self.trusted.gid != publisher.gid:
            self.retired.add(self.trusted.gid)
        self.retired.discard(publisher.gid)
        self.trusted = publisher
