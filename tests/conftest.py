"""Put the repo's pure-Python packages on sys.path so unit tests run without colcon."""

import sys
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent
for _pkg in reversed(("hdd_common", "hdd_plant_pkg", "hdd_controller_pkg", "hdd_tools")):
    _path = str(_ROOT / _pkg)
    if _path not in sys.path:
        sys.path.insert(0, _path)
