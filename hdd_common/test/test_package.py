"""`colcon test` of hdd_common: the repository's tests that belong to it (tests/package_tests.py says which)."""
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))
from package_tests import files_of, run  # noqa: E402


def test_hdd_common_tests_pass() -> None:
    assert files_of("hdd_common"), "no test belongs to hdd_common"
    result = run("hdd_common")
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
