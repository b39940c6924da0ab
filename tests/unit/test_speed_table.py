"""docs/speed.md's figures are generated from benchmarks/results.json (bringup_scripts/update_speed_table.py)."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("update_speed_table", REPO / "bringup_scripts" / "update_speed_table.py")
assert _spec is not None and _spec.loader is not None
speed = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(speed)


def test_the_docs_speed_table_is_the_benchmarks_own() -> None:
    assert speed.main(["--check"]) == 0, "run: python bringup_scripts/update_speed_table.py"


def test_every_row_of_the_results_is_in_the_doc() -> None:
    results = json.loads((REPO / "benchmarks" / "results.json").read_text())
    doc = (REPO / "docs" / "speed.md").read_text()
    assert results["table"]
    for row in results["table"]:
        assert f"| {row['measurement']} | {row['ours']} |" in doc


def test_the_block_is_rewritten_and_bad_files_are_refused(tmp_path: Path) -> None:
    results = tmp_path / "results.json"
    results.write_text(json.dumps({"machine": {"cores": 2, "python": "3.11.7", "load_avg_start": [1.25, 1, 1]},
                                   "table": [{"measurement": "a | b", "ours": "1,000 samples/s", "limit": "-",
                                              "ratio": "0.5"}]}))
    doc = tmp_path / "speed.md"
    doc.write_text(f"intro\n{speed.BEGIN}\nold\n{speed.END}\noutro\n")
    assert speed.main([str(results), "--doc", str(doc), "--check"]) == 1
    assert speed.main([str(results), "--doc", str(doc)]) == 0
    text = doc.read_text()
    assert text.startswith(f"intro\n{speed.BEGIN}\n") and text.endswith(f"{speed.END}\noutro\n")
    assert "| a \\| b | 1,000 samples/s | - | 0.5 |" in text and "2 cores, Python 3.11.7, load average 1.2" in text
    assert speed.main([str(results), "--doc", str(doc), "--check"]) == 0
    doc.write_text("no markers\n")
    assert speed.main([str(results), "--doc", str(doc)]) == 1 and doc.read_text() == "no markers\n"
    assert speed.main([str(tmp_path / "missing.json"), "--doc", str(doc)]) == 1
