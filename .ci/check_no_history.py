#!/usr/bin/env python3
"""The hand-written docs and the code's comments describe the product as it is: no history in them.

Flags, in every tracked Markdown file but CHANGELOG.md and the generated ones, and in the comments and docstrings of
every tracked .py file:
- a commit-like hash: 7 to 40 hex digits with at least one digit and one letter a-f (not after `0x`);
- an ISO date (YYYY-MM-DD);
- an issue number (the word issue, or issues, then a number, with or without '#').
History goes into CHANGELOG.md and git. Generated reports may name the version they were made at, so GENERATED
files and the generated blocks inside a doc (between `<!-- begin results:...` / `<!-- end results:...`, or
`<!-- table2:begin` / `<!-- table2:end` markers) are not checked.

    python .ci/check_no_history.py    # exit 0: nothing found; 1: each finding as file:line: what
"""
from __future__ import annotations

import ast
import io
import re
import subprocess
import sys
import tokenize
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SKIPPED = ("CHANGELOG.md",)
# Written by the project's commands (each says so in its first lines), not by hand.
GENERATED = ("docs/results/", "docs/tuning.md", "hdd_tools/hdd_tools/web/node_modules/")
# Hashes that are not history: each with why it may stand in the docs.
ALLOWED = {
    "11e873a": "the only commit of macs-lab/NSS-HDD-Benchmark, the source the benchmark plant's data is cited from",
}
BLOCK_BEGIN = re.compile(r"<!-- (begin results:\S+|table2:begin)")
BLOCK_END = re.compile(r"<!-- (end results:\S+|table2:end)")

# Not inside a word, after `0x` or a decimal point, nor before an exponent's sign (3.787878787878788e-05).
HASH = re.compile(r"(?<![0-9A-Za-z_.])(?<!0x)(?=[0-9a-f]*[0-9])(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}(?![0-9A-Za-z_+-])")
DATE = re.compile(r"(?<![\d-])(?:19|20)\d\d-(?:0[1-9]|1[0-2])-(?:0[1-9]|[12]\d|3[01])(?![\d-])")
ISSUE = re.compile(r"\bissues?\s*#?\d+\b", re.IGNORECASE)
PATTERNS = (("a commit hash", HASH), ("a date", DATE), ("an issue number", ISSUE))


def findings(text: str) -> list[str]:
    """What one line (or comment) names that is history: ['a date: YYYY-MM-DD', ...]."""
    return [f"{what}: {m.group(0)}" for what, pattern in PATTERNS for m in pattern.finditer(text)
            if m.group(0) not in ALLOWED]


def markdown_lines(text: str) -> Iterator[tuple[int, str]]:
    """(line number, line) of a doc, leaving out its generated blocks."""
    inside = False
    for number, line in enumerate(text.splitlines(), start=1):
        if BLOCK_BEGIN.search(line):
            inside = True
        elif BLOCK_END.search(line):
            inside = False
        elif not inside:
            yield number, line


def python_prose(source: str) -> Iterator[tuple[int, str]]:
    """(line number, text) of every comment and docstring of a Python source."""
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            yield tok.start[0], tok.string
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
                for offset, line in enumerate(first.value.value.splitlines()):
                    yield first.lineno + offset, line


def check_file(path: Path, text: str) -> list[str]:
    """Every finding of one file, as 'path:line: what'."""
    lines = python_prose(text) if path.suffix == ".py" else markdown_lines(text)
    return [f"{path}:{number}: names {found}" for number, line in lines for found in findings(line)]


def checked_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "*.md", "*.py"], cwd=REPO, capture_output=True, text=True,
                         check=True).stdout.split()
    return [Path(f) for f in out
            if Path(f).name not in SKIPPED and not f.startswith(GENERATED) and (REPO / f).exists()]


def main() -> int:
    bad = []
    for path in checked_files():
        bad += check_file(path, (REPO / path).read_text(encoding="utf-8"))
    for line in bad:
        print(line, file=sys.stderr)
    if bad:
        print(f"check_no_history: {len(bad)} finding(s); history belongs in CHANGELOG.md", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
