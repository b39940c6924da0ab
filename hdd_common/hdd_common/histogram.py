"""Percentiles from a histogram of 1-unit bins (the plant's round-trip latencies: bounded memory at any run length)."""
from __future__ import annotations

import math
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
