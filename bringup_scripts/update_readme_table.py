#!/usr/bin/env python3
"""Rewrite the Table 2 block of docs/results/table2.md (between the study's two marker comments) from a study report,
so that the table the README points to is the report's, never typed by hand.

Usage: python bringup_scripts/update_readme_table.py [REPORT] [--readme docs/results/table2.md]
(REPORT defaults to docs/results/report.md; --readme names the file holding the block). Exit 1 with one line on stderr when a file or a marker is missing.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdd_tools.experiments.study import TABLE2_BEGIN, TABLE2_END

REPO = Path(__file__).resolve().parents[1]


class MarkerError(ValueError):
    """A file lacks the begin/end markers (or has them out of order)."""


def block(text: str, where: str) -> tuple[int, int]:
    """(start, end) of the text between the markers (exclusive of both)."""
    start, end = text.find(TABLE2_BEGIN), text.find(TABLE2_END)
    if start < 0 or end < 0 or end < start:
        raise MarkerError(f"{where}: no '{TABLE2_BEGIN}' ... '{TABLE2_END}' block")
    return start + len(TABLE2_BEGIN), end


TABLE2_PAGE = REPO / "docs" / "results" / "table2.md"
"""The page holding the Table 2 block (the README links to it)."""


def update_readme(report: Path, readme: Path = TABLE2_PAGE) -> Path:
    """Copy the report's Table 2 block into the README's; returns the README path."""
    source = Path(report).read_text(encoding="utf-8")
    a, b = block(source, str(report))
    text = Path(readme).read_text(encoding="utf-8")
    c, d = block(text, str(readme))
    Path(readme).write_text(text[:c] + source[a:b] + text[d:], encoding="utf-8")
    return Path(readme)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", nargs="?", default=str(REPO / "docs" / "results" / "report.md"))
    parser.add_argument("--readme", default=str(TABLE2_PAGE), help="the file holding the block (%(default)s)")
    args = parser.parse_args(argv)
    try:
        print(f"updated {update_readme(Path(args.report), Path(args.readme))}")
    except (OSError, MarkerError) as exc:
        print(f"update_readme_table: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
