"""The docs name only paths that exist (.ci/check_doc_paths.py), and the check itself finds a missing one."""
from __future__ import annotations

from pathlib import Path

from scripts import REPO, load_script

check = load_script(".ci/check_doc_paths.py")


def test_every_path_the_docs_name_exists() -> None:
    problems = {str(doc.relative_to(REPO)): check.missing_paths(doc) for doc in check.markdown_files()}
    assert {doc: paths for doc, paths in problems.items() if paths} == {}


def test_the_check_sees_the_docs() -> None:
    names = {doc.relative_to(REPO).as_posix() for doc in check.markdown_files()}
    assert "README.md" in names and "CHANGELOG.md" not in names


def test_a_missing_path_is_found(monkeypatch) -> None:
    doc = REPO / "docs" / "x.md"  # never written: its text comes from the stand-in read_text
    text = ("Run `bringup_scripts/run_tests.sh` and read hdd_tools/hdd_tools/bag/reader.py, `hdd_common/jit.py`, "
            "`engine/simulator.py` and [faults](faults.md).\n"
            "Gone: `hdd_tools/no_such_module.py`, bringup_scripts/no_such.sh and [a link](no_such_page.md).\n"
            "Outside: `example1/evperf.m`, `/tmp/demo/logs/controller.log`, https://example.org/a/b.md, "
            "a topic `/hdd/command`, a type `hdd_interfaces/msg/FaultEvent`.\n")
    real_read = Path.read_text
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: text if self == doc else real_read(self, *a, **k))
    missing = check.missing_paths(doc)
    assert missing == ["bringup_scripts/no_such.sh", "hdd_tools/no_such_module.py", "no_such_page.md"]
