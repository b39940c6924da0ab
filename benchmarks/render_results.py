#!/usr/bin/env python3
"""Render the measured figures of the docs from the benchmarks' JSON files, so that no figure is typed by hand.

    python benchmarks/render_results.py            # rewrite every generated block
    python benchmarks/render_results.py --check    # exit 1 when a block differs from what its JSON gives

Each block stands in a doc between two marker comments naming the JSON file it comes from:

    <!-- begin results:NAME (generated from benchmarks/X.json by benchmarks/render_results.py) -->
    ...
    <!-- end results:NAME -->

BLOCKS lists them. Exit 1 with one line on stderr when a JSON file or a marker is missing.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hdd_common.number_format import format_number

REPO = Path(__file__).resolve().parents[1]

SCRIPT = "benchmarks/render_results.py"
SECTOR_RATE = 26_400  # samples/s: the HDD benchmark's sector rate (docs/hdd-benchmark.md)


class MarkerError(ValueError):
    """A doc lacks a block's begin/end markers, or has them out of order or twice."""


def _rate(x: float | None) -> str:
    return format_number(x, plain_from=1, thousands=True)


def _ratio(x: float | None) -> str:
    return format_number(x, 3, fixed=True)


def _cell(value: object) -> str:
    return str(value).replace("|", "\\|")


def _table(header: list[str], rows: list[list[Any]]) -> list[str]:
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows])


def _load(load: Any) -> str:
    """A load average, or the first of getloadavg's three."""
    value = load[0] if isinstance(load, (list, tuple)) else load
    return format_number(value, 1, fixed=True)


def render_loop(results: dict[str, Any]) -> list[str]:
    """benchmarks/bench_loop.py's table as it wrote it, after the machine it ran on."""
    machine = results.get("machine", {})
    load = machine.get("load_avg_start")
    head = (f"Measured by `python benchmarks/bench_loop.py` on {machine.get('cores', '?')} cores, Python "
            f"{machine.get('python', '?')}" + (f", load average {_load(load)} at the start" if load else "") + ".")
    rows = [[row.get(k, "") for k in ("measurement", "ours", "limit", "ratio")] for row in results.get("table", [])]
    return [head, "", *_table(["measurement", "ours", "limit or target", "ratio"], rows)]


def render_batch(results: dict[str, Any]) -> list[str]:
    """bench_batch.py: the engine's warm rate beside the C reference's, timed in turns in one process."""
    rows = [[r["controller"], f"{r['runs']} x {r['samples']}", r["workers"], _rate(r["samples_per_s"]),
             format_number(r["cpu_ns_per_sample"], 3, plain_from=100), _rate(r.get("c_samples_per_s")),
             _ratio(r.get("ratio_to_c")), _rate(r["cold_samples_per_s"])] for r in results["rows"]]
    return [f"Measured by `{results['command']}`; the C reference built with `{results['c_reference']}`.", "",
            *_table(["controller", "runs x samples", "threads", "engine samples/s (warm)", "CPU ns per sample",
                     "C reference samples/s", "engine / C", "engine samples/s (first call)"], rows)]


def render_benchmark_plant(results: dict[str, Any]) -> list[str]:
    """bench_benchmark_plant.py: the composed graph against the sector rate, the engine's loop against C."""
    rows = []
    for name, r in results["rows"].items():
        if "ratio_to_sector_rate" in r:
            rows.append([name, _rate(r["samples_per_s"]), f"{_rate(SECTOR_RATE)} (sector rate)",
                         _ratio(r["ratio_to_sector_rate"])])
        else:
            rows.append([name, _rate(r["samples_per_s"]), f"{_rate(r.get('c_samples_per_s'))} (C reference)",
                         _ratio(r.get("ratio_to_c"))])
    return [f"Measured by `{results['command']}` on {results.get('cpus', '?')} cores, load average "
            f"{_load(results['load_before'])} before and {_load(results['load_after'])} after.", "",
            *_table(["row", "samples/s", "compared with", "ratio"], rows)]


def render_sweep(results: dict[str, Any]) -> list[str]:
    """bench_sweep.py: wall time, rate, worker CPU and the C reference of one task, per cluster size."""
    rows = [[r["workers"], r["runs"], format_number(r["samples"], thousands=True),
             format_number(r["wall_s"], 1, fixed=True), _rate(r["samples_per_s"]), _ratio(r.get("speed_up")),
             format_number(r["cpu_s"], 1, fixed=True), _rate(r["samples_per_cpu_s"]), _rate(r.get("c_samples_per_s")),
             _ratio(r.get("ratio_to_c")), f"{_load(r['load_before'])} / {_load(r['load_after'])}"]
            for r in results["rows"]]
    return [f"Measured by `{results['command']}`.", "",
            *_table(["workers", "runs", "samples", "wall [s]", "samples/s", "speed-up", "worker CPU [s]",
                     "samples per CPU-s", "C reference samples/s (one task)", "engine / C",
                     "load average before / after"], rows)]


def _slope(points: list[tuple[int, int]]) -> float:
    """Least-squares bytes per sample through (samples, bytes)."""
    from bench_memory import slope  # the benchmark's own fit

    return slope(points)


def render_memory(results: dict[str, Any]) -> list[str]:
    """bench_memory.py: peak RSS of a recorded run and of its scoring, and the slope in bytes per sample."""
    mb = 1024 * 1024
    rows = [[format_number(r["samples"], thousands=True), format_number(r["bag_bytes"] / mb, 1, fixed=True),
             format_number(r["run_peak_rss"] / mb, 1, fixed=True), format_number(r["score_peak_rss"] / mb, 1, fixed=True)]
            for r in results["rows"]]
    slopes = {kind: _slope([(r["samples"], r[f"{kind}_peak_rss"]) for r in results["rows"]]) for kind in ("run", "score")}
    return [f"Measured by `{results['command']}`, load average {_load(results['load'])} at the start.", "",
            *_table(["samples", "bag [MiB]", "run: peak RSS [MiB]", "scoring: peak RSS [MiB]"], rows), "",
            f"Least-squares slope: run {format_number(slopes['run'], 3)} bytes per sample, scoring "
            f"{format_number(slopes['score'], 3)} bytes per sample (the bag itself grows by "
            f"{format_number(_slope([(r['samples'], r['bag_bytes']) for r in results['rows']]), 3)})."]


def render_compare(results: dict[str, Any]) -> list[str]:
    """compare_revisions.py: per figure, the median over rounds of HEAD / REV, with the rounds' range."""
    rows = []
    for bench, data in results["benchmarks"].items():
        for key, s in data["summary"].items():
            rows.append([bench, key, _ratio(s["median"]), f"{_ratio(s['min'])}-{_ratio(s['max'])}"])
    return [f"Measured by `{results['command']}`: {results['rounds']} rounds, each running the benchmarks at "
            f"REV ({results['base'][:12]}) and at HEAD ({results['head'][:12]}) in turns; load average "
            f"{_load(results['load_average_start'])} at the start and {_load(results['load_average_end'])} at the end. "
            "Above 1: HEAD is faster.", "",
            *_table(["benchmark", "figure", "median HEAD / REV", "rounds (min-max)"], rows)]


def render_main_job(results: dict[str, Any]) -> list[str]:
    """bench_main_job.py: per round and variant the study's wall time, its loops and the rest; the trust check."""
    rows = []
    for r, rnd in enumerate(results.get("rounds", []), 1):
        same = rnd.get("same_outputs", {})
        for name in results["variants"]:
            res = rnd["results"][name]
            per_run = res["per_run"]
            loops = sum(row["phases"].get("run", row["loop"]) for row in per_run)
            rows.append([r, name, res["runs"], res["samples"], format_number(res["total_s"], 3),
                         format_number(loops, 3), format_number(res["total_s"] - loops, 3),
                         f"{_load(res['load_start'])} / {_load(res['load_end'])}",
                         _ratio(rnd["ratio"]) if name == results["variants"][0] else "",
                         ("yes" if same.get("identical") else "NO") if same else "-"])
    lines = []
    if rows:
        first, second = results["variants"][:2]
        lines += [f"Measured by `{results['command']}`; the variants in turns, each round in both orders. The figure is "
                  f"the ratio {first} / {second} within a round (below 1: {first} is faster), median "
                  f"{_ratio(results['ratio_median'])}; absolute times follow the machine's load.", "",
                  *_table(["round", "variant", "runs", "samples", "main job [s]", "loops [s]", "outside the loops [s]",
                           "load before / after", f"{first} / {second}", "same bags and scores"], rows)]
    trust = results.get("trust_check")
    if trust:
        times = ", ".join(format_number(row["seconds_from_rogue_up_to_refusal"], 3) for row in trust["repeats"])
        lines += ["", f"Trust check with the nodes up (`{results['trust_command']}`; {trust['run']}): a rogue commander "
                  f"refused {times} s after it appeared (median {format_number(trust['median_s'], 3)} s), "
                  f"{trust['rogue_commands_applied']} of its commands applied."]
    return lines


@dataclass(frozen=True)
class Block:
    name: str
    doc: str  # repository-relative
    source: str  # repository-relative JSON file
    render: Callable[[dict[str, Any]], list[str]]

    @property
    def begin(self) -> str:
        return f"<!-- begin results:{self.name} (generated from {self.source} by {SCRIPT}) -->"

    @property
    def end(self) -> str:
        return f"<!-- end results:{self.name} -->"


BLOCKS: tuple[Block, ...] = (
    Block("loop", "docs/speed.md", "benchmarks/results.json", render_loop),
    Block("batch", "docs/speed.md", "benchmarks/results_batch.json", render_batch),
    Block("benchmark_plant", "docs/speed.md", "benchmarks/results_benchmark_plant.json", render_benchmark_plant),
    Block("sweep_benchmark", "docs/speed.md", "benchmarks/results_sweep_benchmark.json", render_sweep),
    Block("sweep_1e9", "docs/speed.md", "benchmarks/results_sweep_1e9.json", render_sweep),
    Block("memory", "docs/speed.md", "benchmarks/results_memory.json", render_memory),
    Block("compare", "docs/speed.md", "benchmarks/results_compare.json", render_compare),
    Block("compare_simulator", "docs/speed.md", "benchmarks/results_compare_simulator.json", render_compare),
    Block("main_job", "docs/speed.md", "benchmarks/results_main_job.json", render_main_job),
)


def rendered(block: Block, text: str, root: Path = REPO) -> str:
    """``text`` (the doc's) with the block's lines regenerated from its JSON file."""
    start, end = text.find(block.begin), text.find(block.end)
    if start < 0 or end < start or text.count(block.begin) != 1 or text.count(block.end) != 1:
        raise MarkerError(f"{block.doc}: no single '{block.begin}' ... '{block.end}' block")
    results = json.loads((root / block.source).read_text(encoding="utf-8"))
    body = "\n".join(block.render(results))
    return text[:start + len(block.begin)] + "\n" + body + "\n" + text[end:]


def render_all(blocks: tuple[Block, ...] = BLOCKS, root: Path = REPO) -> dict[str, tuple[str, str]]:
    """{doc: (its text now, its text with every block regenerated)}."""
    docs: dict[str, tuple[str, str]] = {}
    for block in blocks:
        old, new = docs.get(block.doc, (None, None))
        if old is None:
            old = new = (root / block.doc).read_text(encoding="utf-8")
        assert new is not None
        docs[block.doc] = (old, rendered(block, new, root))
    return docs


def main(argv: list[str] | None = None, blocks: tuple[Block, ...] = BLOCKS, root: Path = REPO) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 when a block is out of date")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench_memory, for its fit
    try:
        docs = render_all(blocks, root)
    except (OSError, ValueError, KeyError) as exc:
        print(f"render_results: error: {exc}", file=sys.stderr)
        return 1
    stale = [doc for doc, (old, new) in docs.items() if old != new]
    if args.check:
        for doc in stale:
            print(f"render_results: {doc} is out of date; run python {SCRIPT}", file=sys.stderr)
        return 1 if stale else 0
    for doc in stale:
        (root / doc).write_text(docs[doc][1], encoding="utf-8")
        print(f"updated {doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
