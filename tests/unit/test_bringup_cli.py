"""Command lines of the bringup scripts: run_fault_suite.py has its own help, not pytest's."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_fault_suite_help_is_its_own() -> None:
    done = subprocess.run([sys.executable, str(REPO / "bringup_scripts" / "run_fault_suite.py"), "--help"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0
    assert done.stdout.startswith("usage: run_fault_suite.py")
    assert "tests/graph/test_faults.py" in done.stdout and "slow" in done.stdout and "--collect-only" not in done.stdout


def test_fault_suite_refuses_an_unknown_option() -> None:
    done = subprocess.run([sys.executable, str(REPO / "bringup_scripts" / "run_fault_suite.py"), "--bogus"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "unrecognized arguments: --bogus" in done.stderr


def test_run_scenario_refuses_a_run_whose_bag_cannot_fit(tmp_path: Path) -> None:
    """A bag larger than the filesystem's free space is refused before anything starts or is written: one line,
    exit 3 (the recorder's own code for a full disk)."""
    import shutil

    from hdd_tools.bag.space import expected_bag_bytes

    samples = 10_000_000
    while expected_bag_bytes(samples, "pd") <= shutil.disk_usage(tmp_path).free:
        samples *= 10
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--scenario", "step",
                           "--controller", "pd", "--out", str(out), "-p", f"num_samples:={samples}"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 3, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "not enough free space" in lines[0] and str(out) in lines[0], done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()


def test_run_scenario_offers_every_controller_type() -> None:
    from hdd_controller_pkg.parameters import CONTROLLER_TYPES

    done = subprocess.run([sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--help"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    offered = " ".join(done.stdout.split()).split("--controller {", 1)[1].split("}", 1)[0].split(",")
    assert "pid" in offered and offered == list(CONTROLLER_TYPES)
