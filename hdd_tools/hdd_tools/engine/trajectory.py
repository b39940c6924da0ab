"""What the engine returns: the recorded series of one run (Trajectory) or of N runs (BatchTrajectory), one field
list for both (Series)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdd_tools.engine.records import Records

PLANT_SERIES = ("t", "y", "q", "q_dot", "z", "friction", "w_in", "w_out", "noise")
CONTROL_SERIES = ("u", "u_raw", "qd", "e1", "e2", "mu", "nn_output", "weight_norm")


@dataclass(slots=True)
class Series:
    """One field per recorded signal, per sample k (u[k] is the command answering y[k]): shape (n,) for one run,
    (N, n) for N runs (row i = run i); t is (n,) in both."""

    t: np.ndarray
    y: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    z: np.ndarray
    friction: np.ndarray
    w_in: np.ndarray
    w_out: np.ndarray
    noise: np.ndarray
    u: np.ndarray
    u_raw: np.ndarray
    qd: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    mu: np.ndarray
    nn_output: np.ndarray
    weight_norm: np.ndarray
    saturated: np.ndarray


def series_fields(records: Records, sample_time: float, run: int | None = None) -> dict[str, np.ndarray]:
    """Series' fields as views of the loop's records: every run's (N, n) with t = k Te, or run ``run``'s (n,) with
    its recorded t; saturated as bool (a copy). A field the records leave out reads NaN (saturated: False)."""
    pick = (lambda a: a) if run is None else (lambda a: a[run])
    fields = {name: pick(records.plant_series(name)) for name in PLANT_SERIES}
    fields.update({name: pick(records.control_series(name)) for name in CONTROL_SERIES})
    if run is None:
        fields["t"] = np.arange(records.num_samples) * sample_time
    saturated = records.control_series("saturated")
    recorded = not records.fields or "saturated" in records.fields
    fields["saturated"] = pick(saturated != 0.0 if recorded else np.broadcast_to(False, saturated.shape))
    return fields


@dataclass(slots=True)
class Trajectory(Series):
    """One run, one row per sample k."""

    controller_type: str
    sample_time: float
    weights: np.ndarray  # shape (n, L+1); (n, 0) when no RISE-NN law ran
    commands: np.ndarray | None = None  # (n, m) on the hdd_benchmark plant: the command of each plant input


@dataclass(slots=True)
class BatchTrajectory(Series):
    """N runs, n samples: every series has shape (N, n) (row i = run i, like Trajectory of run i); views of the
    records (runs, n, fields)."""

    controller_type: list[str]
    sample_time: float
    final_weights: np.ndarray  # (N, L+1): W_n after the last sample (zeros for runs without the NN)
    weights: np.ndarray | None  # (N, n, L+1) W_k per sample when keep_weights=True
    diverged_at: np.ndarray  # (N,) first sample whose y is not finite (a single run raises there), -1 if none
    commands: np.ndarray | None = None  # (N, n, m) hdd_benchmark runs: the command of each plant input per sample

    @property
    def num_runs(self) -> int:
        return self.y.shape[0]

    def row(self, i: int) -> Trajectory:
        """Run i as a Trajectory (views of the batch's arrays; weights only with keep_weights)."""
        series = {name: getattr(self, name)[i] for name in (*PLANT_SERIES[1:], *CONTROL_SERIES, "saturated")}
        weights = self.weights[i] if self.weights is not None else np.zeros((self.t.size, 0))
        if self.weights is not None and self.controller_type[i] != "rise_nn" and self.commands is not None:
            weights = np.zeros((self.t.size, 0))  # as simulate() reports a run without the NN
        return Trajectory(t=self.t, **series, controller_type=self.controller_type[i], sample_time=self.sample_time,
                          weights=weights, commands=None if self.commands is None else self.commands[i])
