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
from collections.abc import Sequence
from dataclasses import dataclass, field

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


NO_COLUMNS = np.empty(0, dtype=np.int64)
_NO_RECORD = np.empty((0, 0, 0))


def record_columns(fields: Sequence[str]) -> np.ndarray:
    """The loop's column of each name of ``fields``: its index in a measurement row (kernels.MEASUREMENT_FIELDS),
    else len(MEASUREMENT_FIELDS) + its index in a controller row (kernels.OUTPUT_FIELDS); ValueError for a name
    in neither or given twice."""
    columns = []
    for name in fields:
        if name in pk.MEASUREMENT_FIELDS:
            columns.append(pk.MEASUREMENT_FIELDS.index(name))
        elif name in ck.OUTPUT_FIELDS:
            columns.append(len(pk.MEASUREMENT_FIELDS) + ck.OUTPUT_FIELDS.index(name))
        else:
            raise ValueError(f"fields: {name!r} is not a recorded field (one of "
                             f"{', '.join(dict.fromkeys(pk.MEASUREMENT_FIELDS + ck.OUTPUT_FIELDS))})")
    if len(set(columns)) != len(columns):
        raise ValueError(f"fields: a name given twice in {list(fields)}")
    return np.array(columns, dtype=np.int64)


@dataclass(slots=True)
class Records:
    """meas (runs, n, 10), ctrl (runs, n, 13), weights (runs, n or 1, L+1), diverged_at (runs,) (-1: none).

    With a selection of ``fields``, meas and ctrl are empty and selected (len(fields), runs, n) holds those fields
    alone (selected[f] is field f's (runs, n) series): 8 bytes per field and sample instead of 184."""

    meas: np.ndarray
    ctrl: np.ndarray
    weights: np.ndarray
    diverged_at: np.ndarray
    fields: tuple[str, ...] = ()
    selected: np.ndarray = field(default_factory=lambda: _NO_RECORD)
    columns: np.ndarray = field(default_factory=lambda: NO_COLUMNS)

    @classmethod
    def allocate(cls, runs: int, n: int, nn_size: int, keep_weights: bool,
                 fields: Sequence[str] | None = None) -> Records:
        """Records to be filled by the loop (uninitialised: the loop writes every sample of a run that does not
        diverge; :meth:`mark_diverged` fills the rest of those that do). ``fields``: record only these (None:
        every field)."""
        # Zeros, not uninitialised: run_loop leaves a block's weights records as they are when it has no RISE-NN
        # run and they would be copied from +0.0.
        weights = np.zeros((runs, n if keep_weights else 1, nn_size))
        diverged_at = np.full(runs, -1, dtype=np.int64)
        if fields is None:
            return cls(pooled_empty((runs, n, len(pk.MEASUREMENT_FIELDS))),
                       pooled_empty((runs, n, len(ck.OUTPUT_FIELDS))), weights, diverged_at)
        columns = record_columns(fields)
        return cls(_NO_RECORD, _NO_RECORD, weights, diverged_at, tuple(fields),
                   pooled_empty((len(columns), runs, n)), columns)

    @property
    def num_samples(self) -> int:
        """Samples recorded per run."""
        return self.selected.shape[2] if self.fields else self.meas.shape[1]

    def loop_arguments(self, keep_weights: bool) -> tuple:
        """run_loop's arguments after (pp, ps, cp, cs, noise, k0, k1)."""
        return self.meas, self.ctrl, self.weights, keep_weights, self.diverged_at, self.selected, self.columns

    def mark_diverged(self) -> None:
        """NaN in every record of a diverged run from its diverged sample on (the measurement row of that sample
        is kept: it holds the non-finite y)."""
        for i in np.flatnonzero(self.diverged_at >= 0):
            k = int(self.diverged_at[i])
            if not self.fields:
                self.meas[i, k + 1:] = np.nan
                self.ctrl[i, k:] = np.nan
            for f, column in enumerate(self.columns.tolist()):
                self.selected[f, i, k + 1 if column < len(pk.MEASUREMENT_FIELDS) else k:] = np.nan

    def _series(self, name: str, full: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
        if not self.fields:
            return full[:, :, names.index(name)]
        if name in self.fields:
            return self.selected[self.fields.index(name)]
        return np.broadcast_to(np.nan, self.selected.shape[1:])

    def plant_series(self, name: str) -> np.ndarray:
        """(runs, n) view of one measurement field (kernels.MEASUREMENT_FIELDS); a field left out of the
        selection reads NaN (a read-only view of one value)."""
        return self._series(name, self.meas, pk.MEASUREMENT_FIELDS)

    def control_series(self, name: str) -> np.ndarray:
        """(runs, n) view of one controller field (kernels.OUTPUT_FIELDS); a field left out of the selection reads
        NaN (a read-only view of one value)."""
        return self._series(name, self.ctrl, ck.OUTPUT_FIELDS)
