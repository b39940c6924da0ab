"""The loop's records and scratch: per run and sample, the measurement row and the controller row (kernels'
layouts).

A batch of 4096 runs x 400 samples records ~300 MB; a fresh allocation costs more page faults than the loop takes
to fill it (measured: 0.13-0.6 s of CPU against the loop's ~0.7 s). So large records come from a small pool of
buffers that are reused once nothing refers to them any more (no trajectory, no view of one): a tuner or a sweep
calling the engine again and again pays the faults once. The values do not depend on it: the loop writes every
record it reports.
"""
from __future__ import annotations

import sys
import threading
from dataclasses import dataclass

import numpy as np

from hdd_controller_pkg import kernels as ck
from hdd_plant_pkg import kernels as pk


POOLED_MIN_SIZE = 1 << 17  # float64s (1 MB): smaller records are allocated afresh (a node's, a single run's)
POOL_ENTRIES = 4  # buffers kept: the meas and ctrl records of two batches


class BufferPool:
    """Flat float64 buffers handed out again once nobody but the pool refers to them.

    A buffer is free when its reference count is the pool's own: every array handed out is a view of it (numpy's
    ``base`` is the buffer), and so is every series of a trajectory made from one, so a live result keeps its
    buffer. At most POOL_ENTRIES buffers are kept; :meth:`release` drops the free ones."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._buffers: list[np.ndarray] = []
        # The count of a buffer only the pool holds, seen the way _free_index sees one (the list's reference, the
        # loop's, the call's): measured rather than assumed, it differs between Python versions.
        probe = [np.empty(1)]
        for i in range(len(probe)):
            buffer = probe[i]
            self._unused_refs = self._refs(buffer)

    @staticmethod
    def _refs(buffer: np.ndarray) -> int:
        return sys.getrefcount(buffer)

    def _free_index(self, size: int) -> int:
        """Index of a free buffer of >= ``size`` values (size 0: any free one), -1 if none."""
        for i in range(len(self._buffers)):
            buffer = self._buffers[i]
            if buffer.size >= size and self._refs(buffer) <= self._unused_refs:
                return i
        return -1

    def take(self, size: int) -> np.ndarray:
        """An uninitialised (size,) float64 array (a view of a pooled buffer when size >= POOLED_MIN_SIZE)."""
        if size < POOLED_MIN_SIZE:
            return np.empty(size)
        with self._lock:  # the view made here is a reference: another thread sees the buffer taken
            i = self._free_index(size)
            if i >= 0:
                return self._buffers[i][:size]
            if len(self._buffers) >= POOL_ENTRIES:
                i = self._free_index(0)
                if i < 0:
                    return np.empty(size)  # every kept buffer is in use: this one is not kept
                del self._buffers[i]
            self._buffers.append(np.empty(size))
            return self._buffers[-1][:size]

    def release(self) -> int:
        """Drop the buffers nobody uses (their memory goes back to the system); returns how many were dropped."""
        dropped = 0
        with self._lock:
            i = self._free_index(0)
            while i >= 0:
                del self._buffers[i]
                dropped += 1
                i = self._free_index(0)
        return dropped


RECORD_POOL = BufferPool()


def pooled_empty(shape: tuple[int, ...]) -> np.ndarray:
    """An uninitialised float64 array of ``shape`` from RECORD_POOL."""
    return RECORD_POOL.take(int(np.prod(shape))).reshape(shape)


@dataclass(slots=True)
class Records:
    """meas (runs, n, 10), ctrl (runs, n, 13), weights (runs, n or 1, L+1), diverged_at (runs,) (-1: none)."""

    meas: np.ndarray
    ctrl: np.ndarray
    weights: np.ndarray
    diverged_at: np.ndarray

    @classmethod
    def allocate(cls, runs: int, n: int, nn_size: int, keep_weights: bool) -> Records:
        """Records to be filled by the loop (uninitialised: the loop writes every sample of a run that does not
        diverge; :meth:`mark_diverged` fills the rest of those that do)."""
        return cls(pooled_empty((runs, n, len(pk.MEASUREMENT_FIELDS))), pooled_empty((runs, n, len(ck.OUTPUT_FIELDS))),
                   np.zeros((runs, n if keep_weights else 1, nn_size)), np.full(runs, -1, dtype=np.int64))

    def loop_arguments(self, keep_weights: bool) -> tuple:
        """run_loop's arguments after (pp, ps, cp, cs, noise, k0, k1)."""
        return self.meas, self.ctrl, self.weights, keep_weights, self.diverged_at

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
