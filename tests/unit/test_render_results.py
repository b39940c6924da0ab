"""The docs' measured figures are the benchmarks' own: each generated block equals what benchmarks/render_results.py
renders from the committed JSON, and the renderer refuses a doc without its markers."""
from __future__ import annotations

import json
from pathlib import Path

from scripts import REPO, load_script

render = load_script("benchmarks/render_results.py")


def test_every_block_is_what_its_json_gives() -> None:
    assert render.main(["--check"]) == 0, "run: python benchmarks/render_results.py"


def test_every_block_stands_once_in_its_doc_and_every_json_is_committed() -> None:
    for block in render.BLOCKS:
        text = (REPO / block.doc).read_text(encoding="utf-8")
        assert text.count(block.begin) == 1 and text.count(block.end) == 1, block.name
        assert (REPO / block.source).is_file(), block.source


def test_every_row_of_the_loop_results_is_in_the_doc() -> None:
    results = json.loads((REPO / "benchmarks" / "results.json").read_text())
    doc = (REPO / "docs" / "speed.md").read_text()
    assert results["table"]
    for row in results["table"]:
        assert f"| {row['measurement']} | {row['ours']} |" in doc


def _block(tmp_path: Path) -> object:
    (tmp_path / "r.json").write_text(json.dumps({"machine": {"cores": 2, "python": "3.11.7",
                                                             "load_avg_start": [1.25, 1, 1]},
                                                 "table": [{"measurement": "a | b", "ours": "1,000 samples/s",
                                                            "limit": "-", "ratio": "0.5"}]}))
    return render.Block("loop", "d.md", "r.json", render.render_loop)


def test_a_block_is_rewritten_between_its_markers_and_only_there(tmp_path: Path) -> None:
    block = _block(tmp_path)
    doc = tmp_path / "d.md"
    doc.write_text(f"intro\n{block.begin}\nold figures\n{block.end}\noutro\n")
    assert render.main(["--check"], blocks=(block,), root=tmp_path) == 1
    assert render.main([], blocks=(block,), root=tmp_path) == 0
    text = doc.read_text()
    assert text.startswith(f"intro\n{block.begin}\nMeasured by") and text.endswith(f"|\n{block.end}\noutro\n")
    assert "| a \\| b | 1,000 samples/s | - | 0.5 |" in text and "2 cores, Python 3.11.7, load average 1.2" in text
    assert "old figures" not in text
    assert render.main(["--check"], blocks=(block,), root=tmp_path) == 0


def test_missing_markers_or_json_are_refused_and_nothing_is_written(tmp_path: Path) -> None:
    block = _block(tmp_path)
    doc = tmp_path / "d.md"
    for text in ("no markers\n", f"{block.end}\n{block.begin}\n", f"{block.begin}\n{block.end}\n{block.begin}\n"):
        doc.write_text(text)
        assert render.main([], blocks=(block,), root=tmp_path) == 1 and doc.read_text() == text
    doc.write_text(f"{block.begin}\n{block.end}\n")
    (tmp_path / "r.json").unlink()
    assert render.main([], blocks=(block,), root=tmp_path) == 1


def test_the_compare_block_says_which_way_the_ratio_reads() -> None:
    lines = render.render_compare({"command": "c", "rounds": 2, "base": "0" * 40, "head": "1" * 40,
                                   "load_average_start": 1.0, "load_average_end": 2.0,
                                   "benchmarks": {"bench_batch.py": {"summary": {
                                       "pd_workers1_samples_per_s": {"median": 1.02, "min": 0.9, "max": 1.1}}}}})
    assert "Above 1: HEAD is faster." in lines[0]
    assert lines[-1] == "| bench_batch.py | pd_workers1_samples_per_s | 1.020 | 0.900-1.100 |"
