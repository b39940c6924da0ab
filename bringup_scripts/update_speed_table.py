#!/usr/bin/env python3
"""Rewrite the speed block of docs/speed.md (between its two marker comments) from benchmarks/results.json, so that
the speed figures in the docs are the benchmark's own rows, never typed by hand.

Usage: python bringup_scripts/update_speed_table.py [RESULTS] [--doc docs/speed.md] [--check]
(RESULTS defaults to benchmarks/results.json, written by `python benchmarks/bench_loop.py`). With --check nothing
is written: exit 1 when the block differs from what RESULTS gives. Exit 1 with one line on stderr when a file or a
marker is missing.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
BEGIN = "<!-- speed:begin (generated from benchmarks/results.json by bringup_scripts/update_speed_table.py) -->"
END = "<!-- speed:end -->"


class MarkerError(ValueError):
    """A file lacks the begin/end markers (or has them out of order)."""


def speed_block(results: dict[str, Any]) -> str:
    """The Markdown of the block: the machine the rows were measured on, then bench_loop.py's table as it wrote it."""
    machine = results.get("machine", {})
    load = machine.get("load_avg_start")
    lines = ["", f"Measured by `python benchmarks/bench_loop.py` on {machine.get('cores', '?')} cores, Python "
             f"{machine.get('python', '?')}" + (f", load average {load[0]:.1f} at the start" if load else "") + ".",
             "", "| measurement | ours | limit or target | ratio |", "|---|---|---|---|"]
    for row in results.get("table", []):
        cells = [str(row.get(k, "")).replace("|", "\\|") for k in ("measurement", "ours", "limit", "ratio")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n\n"


def block(text: str, where: str) -> tuple[int, int]:
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < 0 or end < start:
        raise MarkerError(f"{where}: no '{BEGIN}' ... '{END}' block")
    return start + len(BEGIN), end


def updated(results_path: Path, doc: Path) -> tuple[str, str]:
    """(the doc's text now, its text with the block regenerated)."""
    results = json.loads(Path(results_path).read_text(encoding="utf-8"))
    text = Path(doc).read_text(encoding="utf-8")
    a, b = block(text, str(doc))
    return text, text[:a] + speed_block(results) + text[b:]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="?", default=str(REPO / "benchmarks" / "results.json"))
    parser.add_argument("--doc", default=str(REPO / "docs" / "speed.md"))
    parser.add_argument("--check", action="store_true", help="only check that the block is up to date")
    args = parser.parse_args(argv)
    try:
        old, new = updated(Path(args.results), Path(args.doc))
    except (OSError, ValueError) as exc:
        print(f"update_speed_table: error: {exc}", file=sys.stderr)
        return 1
    if args.check:
        if old != new:
            print(f"update_speed_table: {args.doc} is out of date; run bringup_scripts/update_speed_table.py",
                  file=sys.stderr)
            return 1
        return 0
    Path(args.doc).write_text(new, encoding="utf-8")
    print(f"updated {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
