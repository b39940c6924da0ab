"""Bad input: missing, foreign, empty and truncated files; the CLIs answer with one line."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from mcap.reader import make_reader

from hdd_tools.bag import BagError, BagNotFoundError, EmptyBagError, NotABagError, open_bag

PNG = b"\x89PNG\r\n\x1a\n" + b"\x00\x00\x00\rIHDR" + os.urandom(64)
# The tools without the workspace: the repo's pure-Python packages only (the scorer reads the benchmark's constants).
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(str(Path(__file__).resolve().parents[2] / p) for p in
                                                   ("hdd_tools", "hdd_plant_pkg", "hdd_common"))}


def _bad_paths(tmp_path: Path) -> dict[str, tuple[Path, type[BagError]]]:
    (tmp_path / "notes.txt").write_text("hello, not a bag\n")
    (tmp_path / "image.png").write_bytes(PNG)
    (tmp_path / "random.mcap").write_bytes(os.urandom(4096))
    (tmp_path / "empty.mcap").write_bytes(b"")
    (tmp_path / "emptydir").mkdir()
    return {
        "missing": (tmp_path / "nope", BagNotFoundError),
        "text": (tmp_path / "notes.txt", NotABagError),
        "png": (tmp_path / "image.png", NotABagError),
        "random": (tmp_path / "random.mcap", NotABagError),
        "empty": (tmp_path / "empty.mcap", EmptyBagError),
        "emptydir": (tmp_path / "emptydir", NotABagError),
    }


def _run(module: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                          env=ENV, timeout=120)


def _truncated_copy(bag_dir: Path, dest: Path, fraction: float = 0.5) -> tuple[Path, int]:
    """Cut the bag's .mcap in the middle; return it and the count in complete chunks."""
    src = next(bag_dir.glob("*.mcap"))
    data = src.read_bytes()
    cut = int(len(data) * fraction)
    dest.write_bytes(data[:cut])
    with open(src, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    complete = 0
    with open(src, "rb") as f:
        reader = make_reader(f)
        for index in summary.chunk_indexes:
            if index.chunk_start_offset + index.chunk_length <= cut:
                complete += sum(1 for _ in reader.iter_messages(
                    starting_at=index.message_start_time, ending_at=index.message_end_time))
    return dest, complete


def test_reader_raises_bag_errors(tmp_path: Path) -> None:
    for name, (path, error) in _bad_paths(tmp_path).items():
        with pytest.raises(error) as info:
            open_bag(path)
        assert "\n" not in str(info.value), name


@pytest.mark.parametrize("module", ["hdd_tools.bag.info", "hdd_tools.analysis.scorer"])
def test_cli_one_line_no_traceback(tmp_path: Path, module: str) -> None:
    for name, (path, _) in _bad_paths(tmp_path).items():
        result = _run(module, str(path))
        assert result.returncode == 1, (name, result.stderr)
        assert "Traceback" not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, (name, result.stderr)


def test_truncated_reads_complete_chunks(tmp_path: Path, synth: SimpleNamespace) -> None:
    bag_dir = tmp_path / "full"
    synth.write_run(bag_dir, n=600, chunk_size=4096)
    cut, complete = _truncated_copy(bag_dir, tmp_path / "cut.mcap")
    bag = open_bag(cut)
    assert bag.truncated
    assert 0 < bag.message_count == complete < 2400
    assert bag.truncation_message == (
        f"bag truncated: read {complete} messages up to the last complete chunk")


def test_truncated_any_cut_point(tmp_path: Path, synth: SimpleNamespace) -> None:
    bag_dir = tmp_path / "full"
    synth.write_run(bag_dir, n=200, chunk_size=2048)
    data = next(bag_dir.glob("*.mcap")).read_bytes()
    counts = []
    for cut in list(range(8, 200, 7)) + list(range(200, len(data), 997)):
        path = tmp_path / "cut.mcap"
        path.write_bytes(data[:cut])
        bag = open_bag(path)
        assert bag.truncated
        counts.append(bag.message_count)
    assert counts == sorted(counts) and counts[-1] > 0


def test_truncated_in_bag_dir(tmp_path: Path, synth: SimpleNamespace) -> None:
    """A recorder killed mid-run leaves a directory without metadata.yaml."""
    bag_dir = tmp_path / "full"
    synth.write_run(bag_dir, n=400, chunk_size=4096,
                    custom={"scenario": "step", "controller_type": "pd"})
    crashed = tmp_path / "crashed"
    crashed.mkdir()
    _truncated_copy(bag_dir, crashed / "crashed_0.mcap", 0.6)
    bag = open_bag(crashed)
    assert bag.truncated and bag.custom_data == {}
    assert bag.metadata_records["run_info"]["controller_type"] == "pd"


@pytest.mark.parametrize("module", ["hdd_tools.bag.info", "hdd_tools.analysis.scorer"])
def test_cli_truncated(tmp_path: Path, synth: SimpleNamespace, module: str) -> None:
    bag_dir = tmp_path / "full"
    synth.write_run(bag_dir, n=400, chunk_size=4096, custom={"scenario": "step"})
    cut, complete = _truncated_copy(bag_dir, tmp_path / "cut.mcap")
    result = _run(module, str(cut))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "bag truncated" in lines[0]
    assert result.stdout  # what was read is still reported


def test_full_bag_cli_ok(run_bag: tuple[Path, dict]) -> None:
    bag_dir, _ = run_bag
    result = _run("hdd_tools.bag.info", str(bag_dir))
    assert result.returncode == 0 and result.stderr == ""
    lines = result.stdout.splitlines()
    assert lines[0] == ""
    assert lines[1] == "Files:             run_0.mcap"
    assert lines[3] == "Storage id:        mcap"
    assert lines[4] == "ROS Distro:        jazzy"
    assert lines[5] == "Duration:          0.039900030s"
    assert lines[8] == "Messages:          1600"
    assert lines[9] == ("Topic information: Topic: /hdd/command | Type: hdd_interfaces/msg/"
                        "VcmCommand | Count: 400 | Serialization Format: cdr")
    assert lines[10].startswith(" " * 19 + "Topic: /hdd/controller_state |")
    assert lines[-2:] == ["Service:           0", "Service information: "]
    shutil.rmtree(bag_dir)
