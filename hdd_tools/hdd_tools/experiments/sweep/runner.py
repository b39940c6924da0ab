"""Run a SweepPlan on Dask distributed: an embedded LocalCluster, or the user's scheduler, the same code either way.

Each task is one ``tasks.run_batch`` (one simulate_batch of ``batch_size`` runs). The rows do not depend on how the
runs are batched nor on which worker runs them (each row of simulate_batch equals the single run), so the table is
the same on any cluster. Results come back as a pyarrow Table in row order.
"""
from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from .plan import BENCHMARK_SCENARIO, RunSpec, SweepPlan, variation_family, variation_index
from .tasks import metrics_of, run_batch, warm_up

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"


class SweepError(RuntimeError):
    """The sweep could not run (no scheduler, a task failed): one line for the user."""


def scheduler_address(address: str | None) -> str | None:
    """The address given, else DASK_SCHEDULER_ADDRESS, else None (embedded cluster)."""
    return address or os.environ.get(SCHEDULER_ENV) or None


@contextmanager
def dask_client(address: str | None = None, workers: int | None = None, timeout: float | None = None) -> Iterator:
    """A distributed.Client on ``address``, or on an embedded LocalCluster of ``workers`` processes (default: one
    per core) with one thread each. The embedded cluster is closed on exit; a user's cluster is left running.
    ``timeout``: seconds to reach the scheduler (default: Dask's distributed.comm.timeouts.connect, 30 s)."""
    import logging

    from distributed import Client, LocalCluster

    if address:
        try:
            client = Client(address, **({} if timeout is None else {"timeout": timeout}))
        except ValueError as exc:  # what distributed says of 'foo' or 'tcp://host:port'
            raise SweepError(f"bad Dask scheduler address {address!r}: {exc}") from None
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.CRITICAL) as cluster, Client(cluster) as client:
        yield client


def groups_of(specs: Sequence[RunSpec]) -> list[list[RunSpec]]:
    """Runs that may share a batch: one controller and one variation family (the paper plant; or one parameter set
    of the benchmark plant, whose variations share the plant's size), ordered by seed, then row: a benchmark
    batch then holds whole seeds, and draws each seed's disturbances once for all its variations."""
    groups: dict[tuple[str, str], list[RunSpec]] = {}
    for spec in specs:
        groups.setdefault((variation_family(spec.plant_variation), spec.controller), []).append(spec)
    return [sorted(group, key=lambda s: (s.seed, s.row)) for group in groups.values()]


def batches(specs: Sequence[RunSpec], batch_size: int) -> list[list[RunSpec]]:
    """Batches of at most ``batch_size`` runs of one group (groups_of): the batch simulator runs one chunk per
    controller kind (its per-sample cost is nearly fixed per chunk), and a plant variation may change what every
    run of a batch must share (sample time, number of samples, plant size)."""
    return [group[i:i + batch_size] for group in groups_of(specs) for i in range(0, len(group), batch_size)]


def default_batch_size(runs: int, workers: int) -> int:
    """About two tasks per worker: a batch's cost per step is nearly fixed up to thousands of runs (numpy calls
    over all its runs at once), so fewer, bigger batches are faster; two per worker keep the progress bar moving
    and let a fast worker take over. At most 4096 runs (the batch simulator's chunk for RISE-NN), at least 16."""
    return max(16, min(4096, math.ceil(runs / max(1, 2 * workers))))


def benchmark_batches(specs: Sequence[RunSpec]) -> list[list[RunSpec]]:
    """The default benchmark batches: one seed's variations of a parameter set and a controller (30 or 54 runs; the
    seed's disturbances are drawn once for them). The loop steps each run on its own (no per-batch saving beyond
    that), and the runs' disturbance sequences are kept for the whole run (~40 bytes a sample), so bigger batches
    would only cost memory."""
    out = []
    for group in groups_of(specs):  # sorted by seed
        for seed in dict.fromkeys(s.seed for s in group):
            out.append([s for s in group if s.seed == seed])
    return out


@dataclass
class SweepResult:
    table: pa.Table
    wall_time: float  # seconds from the first task submitted to the last result
    workers: int
    tasks: int

    @property
    def samples(self) -> int:
        return int(np.sum(self.table.column("num_samples").to_numpy()))


def run_sweep(plan: SweepPlan, client, batch_size: int | None = None, progress: bool = True,
              num_samples: int | None = None, online: bool = True) -> SweepResult:
    """Run every run of ``plan`` on ``client`` (a distributed.Client); a progress bar with ETA on stderr.
    ``online``: the benchmark plant's rows from the loop's online PES sums (tasks.run_batch), no trajectory kept;
    False: from the recorded y and qd."""
    from distributed import as_completed
    from tqdm import tqdm

    specs = plan.runs()
    workers = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))
    if plan.scenario == BENCHMARK_SCENARIO and not batch_size:
        groups = benchmark_batches(specs)
    else:
        groups = batches(specs, batch_size or default_batch_size(len(specs), workers))
    client.run(warm_up, plan.scenario)  # every worker loads the kernels before the clock starts
    t0 = time.perf_counter()
    futures = [client.submit(run_batch, plan.scenario, group, online, pure=False) for group in groups]
    parts: list[dict[str, np.ndarray]] = []
    bar = tqdm(total=len(specs), unit="run", desc="sweep", disable=not progress, smoothing=0.1)
    try:
        for future in as_completed(futures):
            try:
                part = future.result()
            except Exception as exc:  # noqa: BLE001 - a worker's error, said in one line
                raise SweepError(f"a sweep task failed: {type(exc).__name__}: {exc}") from None
            parts.append(part)
            bar.update(len(part["row"]))
    finally:
        bar.close()
        for future in futures:
            future.cancel()
    wall = time.perf_counter() - t0
    return SweepResult(results_table(plan, specs, parts), wall, workers, len(groups))


def results_table(plan: SweepPlan, specs: Sequence[RunSpec], parts: list[dict[str, np.ndarray]]) -> pa.Table:
    """One row per run: row, plant_variation, controller, scenario, seed, every axis, num_samples, the overrides
    that rebuild it, diverged_at and the metrics; in row order."""
    import json

    merged = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    order = np.argsort(merged["row"], kind="stable")
    if not np.array_equal(merged["row"][order], np.arange(len(specs))):
        raise SweepError("sweep results are missing rows")
    columns: dict[str, object] = {
        "row": pa.array([s.row for s in specs], pa.int64()),
        "plant_variation": pa.array([s.plant_variation for s in specs], pa.string()),
        "controller": pa.array([s.controller for s in specs], pa.string()),
        "scenario": pa.array([plan.scenario] * len(specs), pa.string()),
        "seed": pa.array([s.seed for s in specs], pa.int64()),
    }
    if plan.scenario == BENCHMARK_SCENARIO:  # the variation's numbers, for grouping (the name has them too)
        index = [variation_index(s.plant_variation) for s in specs]
        columns["parameter_set"] = pa.array([ps for ps, _ in index], pa.int64())  # type: ignore[misc]
        columns["variation"] = pa.array([v for _, v in index], pa.int64())  # type: ignore[misc]
    for axis in plan.axes:
        columns[axis.name] = pa.array([dict(s.point)[axis.name] for s in specs], pa.float64())
    columns["num_samples"] = pa.array(merged["num_samples"][order], pa.int64())
    columns["overrides"] = pa.array([json.dumps(list(s.overrides)) for s in specs], pa.string())
    columns["diverged_at"] = pa.array(merged["diverged_at"][order], pa.int64())
    for m in metrics_of(plan.scenario):
        columns[m] = pa.array(merged[m][order], pa.float64())
    return pa.table(columns)
