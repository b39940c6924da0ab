"""The scorer's command line on bad options and several bags."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest
from hdd_tools.analysis.scorer import column_labels, main


def test_markdown_into_a_missing_directory_is_one_line(tmp_path: Path, synth: SimpleNamespace,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    synth.write_run(tmp_path / "run" / "bag")
    assert main([str(tmp_path / "run" / "bag"), "--markdown", "/nonexistent/dir/x.md"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "/nonexistent/dir does not exist" in err[0]


@pytest.mark.parametrize("window", [["5", "1"], ["1", "1"], ["-1", "2"], ["nan", "1"]])
def test_energy_window_must_be_increasing(tmp_path: Path, synth: SimpleNamespace,
                                          capsys: pytest.CaptureFixture[str], window: list[str]) -> None:
    synth.write_run(tmp_path / "run")
    assert main([str(tmp_path / "run"), "--energy-window", *window]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "START < END" in err[0]


def test_columns_named_after_the_runs(tmp_path: Path, synth: SimpleNamespace,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "runs" / "step_rise_nn" / "bag", tmp_path / "runs" / "step_pd" / "bag"
    synth.write_run(a)
    synth.write_run(b, controller="pd", n_weights=0)
    assert main([str(a), str(b)]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "| metric | step_rise_nn | step_pd |"


@pytest.mark.parametrize("paths, labels", [
    (["out/a/bag", "out/b/bag"], ["a", "b"]),
    (["x/run/bag", "y/run/bag"], ["x/run", "y/run"]),  # same run name: the parent tells them apart
    (["out/a/bag/bag_0.mcap"], ["a"]),
    (["rise", "pd"], ["rise", "pd"]),
    (["bag"], ["bag"]),
])
def test_column_labels(paths: list[str], labels: list[str]) -> None:
    assert column_labels(paths) == labels
