"""The loop's records and scratch: per run and sample, the measurement row and the controller row (kernels'
layouts)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdd_controller_pkg import kernels as ck
from hdd_plant_pkg import kernels as pk


@dataclass(slots=True)
class Records:
    """meas (runs, n, 10), ctrl (runs, n, 13), weights (runs, n or 1, L+1), diverged_at (runs,) (-1: none)."""

    meas: np.ndarray
    ctrl: np.ndarray
    weights: np.ndarray
    diverged_at: np.ndarray
    work: np.ndarray  # (PLANT_WORK, runs) scratch of the plant's RK4
    command: np.ndarray  # (runs,) scratch: the commands of the current sample

    @classmethod
    def allocate(cls, runs: int, n: int, nn_size: int, keep_weights: bool) -> Records:
        """Records to be filled by the loop (uninitialised: the loop writes every sample of a run that does not
        diverge; :meth:`mark_diverged` fills the rest of those that do)."""
        return cls(np.empty((runs, n, len(pk.MEASUREMENT_FIELDS))), np.empty((runs, n, len(ck.OUTPUT_FIELDS))),
                   np.zeros((runs, n if keep_weights else 1, nn_size)), np.full(runs, -1, dtype=np.int64),
                   np.zeros((pk.PLANT_WORK, runs)), np.zeros(runs))

    def loop_arguments(self, keep_weights: bool) -> tuple:
        """run_loop's arguments after (pp, ps, cp, cs, noise, k0, k1)."""
        return self.meas, self.ctrl, self.weights, keep_weights, self.diverged_at, self.work, self.command

    def mark_diverged(self) -> None:
        """NaN in every record of a diverged run from its diverged sample on (the measurement row of that sample
        is kept: it holds the non-finite y)."""
        for i in np.flatnonzero(self.diverged_at >= 0):
            k = int(self.diverged_at[i])
            self.meas[i, k + 1:] = np.nan
            self.ctrl[i, k:] = np.nan

    def plant_series(self, name: str) -> np.ndarray:
        """(runs, n) view of one measurement field (kernels.MEASUREMENT_FIELDS)."""
        return self.meas[:, :, pk.MEASUREMENT_FIELDS.index(name)]

    def control_series(self, name: str) -> np.ndarray:
        """(runs, n) view of one controller field (kernels.OUTPUT_FIELDS)."""
        return self.ctrl[:, :, ck.OUTPUT_FIELDS.index(name)]
