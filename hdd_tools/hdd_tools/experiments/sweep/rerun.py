"""Re-run one row of a sweep through the node graph, recorded, scored from its bag, compared with the row."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hdd_tools.analysis.scorer import score_bag

from .plan import BENCHMARK_SCENARIO
from .results import read_results, row_config, row_of
from .tasks import METRICS, PES_METRICS

RTOL = 1e-9  # the node graph equals the in-process simulator bit for bit; this is the stated bound


@dataclass
class Comparison:
    metric: str
    sweep: float
    rerun: float

    @property
    def relative_difference(self) -> float:
        if math.isnan(self.sweep) and math.isnan(self.rerun):
            return 0.0
        if self.sweep == self.rerun:
            return 0.0
        return abs(self.rerun - self.sweep) / max(abs(self.sweep), abs(self.rerun))

    @property
    def equal(self) -> bool:
        return self.relative_difference <= RTOL  # NaN (one side only) compares False


def rerun_row(results: Path, row: int, run_dir: Path, composed: bool = False,
              timeout: float = 300.0) -> tuple[dict[str, Any], list[Comparison]]:
    """Run row ``row`` of ``results`` through the node graph (separate processes, or composed in this one) into
    ``run_dir``; (the row, one Comparison per metric). Raises ResultsError, ConfigError or RunFailed."""
    from hdd_tools.rostools.ros_domain import ensure_own_domain

    table, _ = read_results(results)
    record = row_of(table, row)
    benchmark = record["scenario"] == BENCHMARK_SCENARIO
    cfg = row_config(record)
    ensure_own_domain()
    if composed:
        from hdd_tools.rostools.composed import run_composed

        result = run_composed(cfg, run_dir, record=True, timeout=timeout, quiet=True)
    else:
        from hdd_tools.rostools.graph_runner import run_graph

        result = run_graph(cfg, run_dir, record=True, timeout=timeout)
    score = score_bag(result.bag, pes=benchmark)
    if benchmark:  # the PES block, as scorer --pes prints it
        return record, [Comparison(m, float(record[m]), float(score["pes"][key])) for m, key in PES_METRICS.items()]
    return record, [Comparison(m, float(record[m]), float(score.get(m, math.nan))) for m in METRICS
                    if m in record]


def comparison_markdown(record: dict[str, Any], comparisons: list[Comparison]) -> str:
    lines = [f"row {record['row']}: {record['controller']}, {record['scenario']}, seed {record['seed']}", "",
             "| metric | sweep | node graph | relative difference |", "|---|---|---|---|"]
    for c in comparisons:
        lines.append(f"| {c.metric} | {c.sweep:.17g} | {c.rerun:.17g} | {c.relative_difference:.3g} |")
    return "\n".join(lines) + "\n"
