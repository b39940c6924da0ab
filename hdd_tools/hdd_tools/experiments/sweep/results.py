"""Sweep results on disk: one Parquet file, one row per run, the plan and provenance in the file's metadata."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from hdd_tools.engine.run_config import RunConfig, build_run_config

METADATA_KEY = b"hdd_sweep"


class ResultsError(ValueError):
    """A results file that cannot be read or does not hold that row: one line for the user."""


def write_results(table: pa.Table, path: Path, info: dict[str, Any]) -> Path:
    """Write ``table`` with ``info`` (plan, command, version, timing) as JSON under the metadata key."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = dict(table.schema.metadata or {})
    meta[METADATA_KEY] = json.dumps(info, sort_keys=True).encode()
    pq.write_table(table.replace_schema_metadata(meta), path)
    return path


def read_results(path: Path) -> tuple[pa.Table, dict[str, Any]]:
    """(table, info) of a results file; ResultsError when it is not a sweep's Parquet file."""
    try:
        table = pq.read_table(path)
    except FileNotFoundError:
        raise ResultsError(f"{path}: no such file") from None
    except (OSError, pa.ArrowInvalid) as exc:
        raise ResultsError(f"{path}: not a Parquet file ({exc})") from None
    meta = table.schema.metadata or {}
    if METADATA_KEY not in meta or not {"row", "controller", "scenario", "overrides"} <= set(table.column_names):
        raise ResultsError(f"{path}: not a sweep results file (no {METADATA_KEY.decode()} metadata)")
    return table, json.loads(meta[METADATA_KEY])


def row_of(table: pa.Table, row: int) -> dict[str, Any]:
    """The row whose ``row`` column is ``row``, as a plain dict."""
    rows = table.column("row").to_pylist()
    if row not in rows:
        raise ResultsError(f"no row {row}: the file holds rows {min(rows)}..{max(rows)}")
    return {name: table.column(name)[rows.index(row)].as_py() for name in table.column_names}


def row_config(record: dict[str, Any]) -> RunConfig:
    """The RunConfig of a results row, built from its scenario, controller and overrides alone."""
    return build_run_config(record["scenario"], record["controller"], overrides=json.loads(record["overrides"]))


def same_results(a: pa.Table, b: pa.Table) -> bool:
    """Equal column for column, bit for bit (NaN equals NaN; pyarrow's Table.equals says NaN != NaN)."""
    import numpy as np

    if a.column_names != b.column_names or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x, y = a.column(name), b.column(name)
        if pa.types.is_floating(x.type):
            xs, ys = x.to_numpy(), y.to_numpy()
            if xs.dtype != ys.dtype or not np.array_equal(xs.view(np.uint64), ys.view(np.uint64)):
                return False
        elif x.to_pylist() != y.to_pylist():
            return False
    return True
