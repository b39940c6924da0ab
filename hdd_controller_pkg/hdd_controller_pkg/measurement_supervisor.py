"""What the controller node does with each measurement of a plant run, without ROS (docs/faults.md).

One supervisor per plant run, as seen by the controller: the sample it expects next, the last good measurement
and the last command (held for a refused or untrusted measurement), when a plant was last matched, and the counts
its fault events and its stop line name. A new plant run (sample 0 again, or the trusted plant gone) gets a fresh
one, so that each run is answered as by a freshly started controller.
"""
from __future__ import annotations

from hdd_common import topics
from hdd_common.commander_guard import Verdict
from hdd_common.loop_supervision import trusted_left

# s: a plant run is over when no plant publishes measurements for this long; the controller then waits for the next
PLANT_GONE_TIMEOUT = 2.0

# What a measurement for sample k is (MeasurementSupervisor.order).
IN_ORDER = "in_order"  # the sample expected next (or the first of a run): the law answers it
NEW_RUN = "new_run"  # sample 0 again from the trusted plant: a new run of it (a managed plant activated again)
STALE = "stale"  # a sample already answered (stale or duplicated): never computed twice
GAP = "gap"  # ahead: the plant ran samples with its safe command while we were silent; the law restarts at k


class MeasurementSupervisor:
    """One plant run of the controller (module docstring)."""

    def __init__(self) -> None:
        self.next_k: int | None = None  # the sample expected next; None before the run's first
        self.last_y: float | None = None  # last good measurement (held for a refused one)
        self.plant_seen_at: float | None = None  # last wall time a plant publisher was matched, once running
        self.untrusted_k0: int | None = None  # first sample answered untrusted; None = trusted
        self.held_command: tuple[float, float, bool] = (0.0, 0.0, False)  # (u, u_raw, saturated) last computed
        self.measurements_untrusted = 0
        self.fault_k, self.fault_stamp = 0, None  # the sample (and stamp) a fault event names
        self.ignored = 0
        self.refused = 0  # non-finite measurements (answered with the last command, the law not updated)

    def order(self, k: int) -> str:
        """IN_ORDER, NEW_RUN, STALE (counted as ignored) or GAP."""
        next_k = self.next_k
        if next_k is None or k == next_k:
            return IN_ORDER
        if k == 0:
            return NEW_RUN
        if k < next_k:
            self.ignored += 1
            return STALE
        return GAP

    def restart_at(self, k: int) -> str:
        """GAP: the law starts again at k (it cannot skip samples); returns the measurement_gap event's detail."""
        detail = f"samples {self.next_k}..{k - 1} ran without this controller; law restarted at {k}"
        self.next_k, self.last_y = None, None
        return detail

    def refuse(self, y: float) -> tuple[float | None, str, str]:
        """A non-finite measurement: (what the law gets instead, or None: answer zero and start at the next good
        one; the event's action; its detail). The law sees the last good measurement: its samples stay
        contiguous, its state finite."""
        self.refused += 1
        if self.last_y is None:
            return None, "zero", f"measurement y = {y!r} refused"
        return self.last_y, "hold", f"measurement y = {y!r} refused; the law gets the last good y = {self.last_y:g}"

    def answered(self, k: int, y: float) -> None:
        self.next_k, self.last_y = k + 1, y

    # --- the plant between measurements
    def watched(self, trusted: object) -> bool:
        """The plant watch has something to look at: a run under way, or a trusted plant. Found between
        measurements, a fault acts from the next one (its event names the first sample the law does not see)."""
        if self.next_k is None:
            return trusted is not None
        self.fault_k = self.next_k
        return True

    def plant_unmatched(self, now: float, matched: int) -> bool:
        """True when no plant has been matched for PLANT_GONE_TIMEOUT during a run."""
        if matched > 0 or self.plant_seen_at is None:
            self.plant_seen_at = now
            return False
        return now - self.plant_seen_at > PLANT_GONE_TIMEOUT

    def plant_left(self, verdict: Verdict, matched: int, bus_fed: bool) -> bool:
        """The trusted plant left the graph (a clean exit leaves at once) while trusted: its run is over."""
        return trusted_left(verdict, matched, bus_fed) and self.untrusted_k0 is None

    def distrust(self) -> None:
        if self.untrusted_k0 is None:
            self.untrusted_k0 = self.fault_k

    def trust_again(self, verdict: Verdict) -> str:
        """The trusted plant alone again: the publisher_trusted event's detail."""
        self.untrusted_k0 = None
        return (f"{verdict.detail(topics.MEASUREMENT)} again; {self.measurements_untrusted} measurements answered "
                "with the held command")

    # --- words
    def gone_text(self, why: str) -> str:
        last = "before its first sample" if self.next_k is None else f"after sample {self.next_k - 1}"
        return (f"{why} {last}; {self.ignored} measurements ignored, {self.refused} refused; the next plant's run "
                "starts the law from its initial state")

    def last_run(self) -> tuple[int, int, int] | None:
        """(next sample, ignored, refused) of a run under way, kept when it ends."""
        return None if self.next_k is None else (self.next_k, self.ignored, self.refused)

    def stopped_text(self, last_run: tuple[int, int, int] | None) -> str:
        """The controller's last line: how the run under way, or else the last one, ended."""
        if self.next_k is None and last_run is not None:  # between plant runs: tell how the last one ended
            next_k, ignored, refused = last_run
            return (f"[hdd_controller] stopped at sample {next_k}: {ignored} measurements ignored, {refused} refused "
                    "(in the last plant run; none since)")
        where = "before its first sample" if self.next_k is None else f"at sample {self.next_k}"
        return f"[hdd_controller] stopped {where}: {self.ignored} measurements ignored, {self.refused} refused"
