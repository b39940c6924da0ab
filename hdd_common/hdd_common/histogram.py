"""Percentiles from a histogram of 1-unit bins (the plant's round-trip latencies: bounded memory at any run length)."""
from __future__ import annotations

import math
from array import array
from collections.abc import Sequence


def histogram_percentiles(counts: Sequence[int], quantiles: Sequence[float]) -> list[float]:
    """The centre (i + 0.5) of the bin holding each quantile q in (0, 1] of the counted values; nan if empty.

    Quantiles must be ascending. Bin i holds values in [i, i + 1)."""
    total = sum(counts)
    if total == 0:
        return [math.nan] * len(quantiles)
    out: list[float] = []
    seen, i = 0, 0
    for q in quantiles:
        while seen + counts[i] < q * total:
            seen += counts[i]
            i += 1
        out.append(i + 0.5)
    return out


class LatencyHistogram:
    """Durations counted in 1-us bins, the last bin for ``bins`` us and more: bounded memory whatever the run length,
    percentiles at the end (the plant's round trip, measurement k published -> command k received)."""

    def __init__(self, bins: int = 100_000) -> None:
        self.bins = bins
        self.counts = array("q", bytes(8 * (bins + 1)))

    def note(self, duration_ns: int) -> None:
        """Count one duration [ns] (negative: none, not counted)."""
        if duration_ns >= 0:
            self.counts[min(duration_ns // 1000, self.bins)] += 1

    def percentiles(self, quantiles: Sequence[float] = (0.5, 0.99)) -> list[float]:
        """The quantiles [us] of the durations counted (histogram_percentiles; nan before any)."""
        return histogram_percentiles(self.counts, quantiles)
