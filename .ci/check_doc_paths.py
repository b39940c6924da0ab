#!/usr/bin/env python3
"""Every repository path the Markdown docs name must exist.

A path is a token such as `hdd_tools/hdd_tools/bag/reader.py`, `docs/faults.md` or a relative link target. It may be
written from the repository root, from the Markdown file's folder, from a ROS package's folder
(`hdd_common/jit.py` for hdd_common/hdd_common/jit.py) or from inside a package (`engine/simulator.py` for
hdd_tools/hdd_tools/engine/simulator.py). A token whose first folder is nowhere in the repository (the benchmark's
own `example1/...` files, `/tmp/...`) names something outside it and is not checked. CHANGELOG.md names files of
the past and is not checked, nor are paths under output/, which the commands write.

    python .ci/check_doc_paths.py    # exit 0: every path found; 1: the missing ones are listed
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EXTENSIONS = ("py", "sh", "md", "json", "yaml", "yml", "xml", "toml", "txt", "msg", "srv", "action", "cfg", "html",
              "js", "ts", "css", "csv", "parquet", "png", "svg", "policy.xml", "ini")
SKIPPED = ("CHANGELOG.md",)
# Folders the commands write into (git-ignored): what the docs name there exists only after a run.
GENERATED = ("output",)
_EXT = "|".join(re.escape(e) for e in sorted(EXTENSIONS, key=len, reverse=True))
# A relative path with at least one folder and a known extension, or a folder ending in '/', not part of a URL.
PATH = re.compile(rf"(?<![\w/.:~$<{{-])((?:[A-Za-z0-9_.-]+/)+(?:[A-Za-z0-9_.-]+\.(?:{_EXT})|))(?![\w/*{{<]|\.\w)")
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")


def markdown_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "*.md"], cwd=REPO, capture_output=True, text=True, check=True).stdout
    files = [REPO / f for f in out.split() if "node_modules" not in f and Path(f).name not in SKIPPED]
    return [f for f in files if f.exists()]


def _package_roots() -> list[Path]:
    """Folders a path may be written from: each ROS package's folder and its Python package inside."""
    roots = []
    for pkg in sorted(REPO.glob("*/package.xml")):
        roots.append(pkg.parent)
        inner = pkg.parent / pkg.parent.name
        if inner.is_dir():
            roots.append(inner)
    return roots


def _bases(doc: Path) -> list[Path]:
    return [REPO, doc.parent, *_package_roots()]


def _claims_repo(token: str, bases: list[Path]) -> bool:
    """Whether the token's first folder is a folder of the repository from one of the bases."""
    first = token.split("/", 1)[0]
    return first not in ("", ".", "..", *GENERATED) and any((b / first).is_dir() for b in bases) or token.startswith("../")


def missing_paths(doc: Path) -> list[str]:
    text = doc.read_text(encoding="utf-8")
    bases = _bases(doc)
    missing = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z]+:", target) or target.startswith("/"):
            continue  # a URL or an absolute path
        if not (doc.parent / target).exists():
            missing.append(target)
    for token in set(PATH.findall(text)):
        if "..." in token or not _claims_repo(token, bases):
            continue
        if not any((b / token).exists() for b in bases):
            missing.append(token)
    return sorted(set(missing))


def main() -> int:
    bad = 0
    for doc in markdown_files():
        for path in missing_paths(doc):
            print(f"{doc.relative_to(REPO)}: names {path}, which does not exist", file=sys.stderr)
            bad += 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
