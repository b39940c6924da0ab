"""Which of the repository's tests belong to which ament package, for `colcon test` (each package's test/ runs its part).

tests/graph (runs of the node graph, started by hdd_tools' runners and tools) and tests/bag belong to hdd_tools. A
unit test belongs to the highest of our packages it imports, in layer order (hdd_common < hdd_plant_pkg <
hdd_controller_pkg < hdd_tools): a plant test that also uses hdd_common is the plant's.
`bash bringup_scripts/run_tests.sh` still runs everything at once.
"""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LAYERS = ("hdd_common", "hdd_plant_pkg", "hdd_controller_pkg", "hdd_tools")


def owner(test_file: Path) -> str:
    """The package a test file belongs to (module docstring)."""
    if test_file.parent.name != "unit":
        return LAYERS[-1]
    imported = set()
    for node in ast.walk(ast.parse(test_file.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            imported.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            imported.add(node.module.split(".")[0])
    ours = [layer for layer in LAYERS if layer in imported]
    return ours[-1] if ours else LAYERS[-1]


def files_of(package: str) -> list[Path]:
    return [path for path in sorted((REPO / "tests").rglob("test_*.py")) if owner(path) == package]


def run(package: str) -> subprocess.CompletedProcess:
    """pytest over the package's test files, from the repository root (its conftest.py files apply)."""
    env = dict(os.environ, PYTEST_DISABLE_PLUGIN_AUTOLOAD="1")
    env.setdefault("HDD_FAULT_SUITE", "1")
    files = [str(path.relative_to(REPO)) for path in files_of(package)]
    return subprocess.run([sys.executable, "-m", "pytest", "-q", *files], cwd=REPO, env=env, capture_output=True,
                          text=True)
