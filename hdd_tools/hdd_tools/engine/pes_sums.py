"""Online PES sums: what the PES scores need of a run, accumulated window by window, no trajectory kept.

The PES of sample k is x_k = ((y_k - qd_k) / pitch) * scale, the operations of evaluation.pes (position_error_tracks,
then the scale of score_pes). Samples k < skip are the transient and left out. Scored sample s = k - skip is sector
s % sectors of revolution s // sectors; the first ``revolutions`` complete revolutions are the RPE/NRPE table, the
rest (fewer than ``sectors`` samples) only count for the total 3 sigma and TPE. Per run and sector, over the
table's revolutions:

- ``sector_sum``: x summed revolution by revolution, starting from revolution 0's value (numpy's sum over axis 0
  of the table adds its rows in that order, so sector_sum / revolutions is the RPE bit for bit);
- ``shift``: revolution 0's x; ``shifted_sum`` and ``shifted_square``: sums of d = x - shift and d * d. A shift
  by one of the sector's own samples keeps the one-pass variance (shifted_square - shifted_sum^2 / R) free of the
  cancellation a plain sum of squares has when the mean is large against the spread;

and ``tail``, the samples after the table (by sector), ``extremes`` (min, max of every scored x) and ``finite``
(every scored x finite). evaluation.pes.score_pes_sums turns them into the scores.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hdd_common.jit import jit


@dataclass(slots=True)
class PesSums:
    """The online PES sums of a batch, (N, sectors) per sum; see the module docstring."""

    sector_sum: np.ndarray
    shift: np.ndarray
    shifted_sum: np.ndarray
    shifted_square: np.ndarray
    tail: np.ndarray
    extremes: np.ndarray
    finite: np.ndarray
    revolutions: int
    tail_samples: int

    @classmethod
    def allocate(cls, runs: int, num_samples: int, skip: int, sectors: int) -> PesSums:
        scored = max(0, num_samples - skip)
        revolutions = scored // sectors
        zeros = np.zeros((runs, sectors))
        return cls(zeros, zeros.copy(), zeros.copy(), zeros.copy(), zeros.copy(), np.zeros((runs, 2)),
                   np.ones(runs, dtype=np.bool_), revolutions, scored - revolutions * sectors)


@jit
def accumulate_pes(meas, ctrl, y_field: int, qd_field: int, k0: int, k1: int, skip: int, sectors: int,
                   revolutions: int, pitch: float, scale: float, sector_sum, shift, shifted_sum, shifted_square,
                   tail, extremes, finite) -> None:
    """Add samples [k0, k1) of every run, recorded at index k - k0 of meas (N, >= k1 - k0, .) and ctrl, to the
    sums (changed in place)."""
    for i in range(meas.shape[0]):
        for k in range(max(k0, skip), k1):
            x = ((meas[i, k - k0, y_field] - ctrl[i, k - k0, qd_field]) / pitch) * scale
            s = k - skip
            r = s // sectors
            j = s - r * sectors
            if r < revolutions:
                if r == 0:
                    shift[i, j] = x
                    sector_sum[i, j] = x
                else:
                    sector_sum[i, j] += x
                d = x - shift[i, j]
                shifted_sum[i, j] += d
                shifted_square[i, j] += d * d
            else:
                tail[i, j] = x
            if s == 0:
                extremes[i, 0] = x
                extremes[i, 1] = x
            else:
                extremes[i, 0] = min(extremes[i, 0], x)
                extremes[i, 1] = max(extremes[i, 1], x)
            if not math.isfinite(x):
                finite[i] = False
