"""Put the repo's pure-Python packages on sys.path so unit tests run without colcon; fixtures every suite uses."""

import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

_ROOT = Path(__file__).resolve().parent.parent
for _pkg in reversed(("hdd_common", "hdd_plant_pkg", "hdd_controller_pkg", "hdd_tools")):
    _path = str(_ROOT / _pkg)
    if _path not in sys.path:
        sys.path.insert(0, _path)


@pytest.fixture
def mount_tmpfs(tmp_path: Path) -> Iterator[Callable[[int], Path]]:
    """``mount_tmpfs(size_mib)``: a small tmpfs below tmp_path, unmounted after the test; skips the test (with the
    reason) where mounting is not permitted (CI runs as root)."""
    mounts: list[Path] = []

    def mount(size_mib: int) -> Path:
        path = tmp_path / f"small_disk{len(mounts)}"
        path.mkdir()
        if shutil.which("mount") is None:
            pytest.skip("no mount command")
        result = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_mib}m", "tmpfs", str(path)],
                                capture_output=True, text=True)
        if result.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {result.stderr.strip() or result.returncode}")
        mounts.append(path)
        return path

    try:
        yield mount
    finally:
        for path in mounts:
            subprocess.run(["umount", "-l", str(path)], check=False)
