"""Each ament package's package.xml declares what its code imports: a rosdep key where one exists, else the PyPI
name in the package.xml's comment on dependencies without a key.

Oracle: the imports themselves (the AST of every module of the package) and the rosdep keys of ros/rosdistro's
rosdep/python.yaml (python3-numpy, -scipy, -yaml, -numba, -matplotlib, -tqdm, -websockets exist there; mcap,
control, distributed, pyarrow, foxglove-sdk, zstandard, lz4 have none).
"""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("hdd_common", "hdd_plant_pkg", "hdd_controller_pkg", "hdd_tools")
ROSDEP_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml", "numba": "python3-numba",
               "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm", "websockets": "python3-websockets"}
ROS_PACKAGES = {"rclpy", "rcl_interfaces", "builtin_interfaces", "rosgraph_msgs", "action_msgs", "ament_index_python",
                "lifecycle_msgs",
                "hdd_interfaces", *PACKAGES}
PYPI_WITHOUT_KEY = {"mcap": "mcap", "mcap_ros2": "mcap-ros2-support", "control": "control", "dask": "dask",
                    "distributed": "distributed", "pyarrow": "pyarrow", "foxglove": "foxglove-sdk",
                    "zstandard": "zstandard", "lz4": "lz4", "rosbags": "rosbags"}
OPTIONAL = {"ros2cli"}  # the real ros2 command, used instead of ros2cli_lite where it is installed


def imports_of(package: str) -> set[str]:
    found: set[str] = set()
    for path in (REPO / package / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                found.add(node.module.split(".")[0])
    return found - set(sys.stdlib_module_names) - {"__future__", package} - OPTIONAL


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_declares_what_the_code_imports(package: str) -> None:
    text = (REPO / package / "package.xml").read_text(encoding="utf-8")
    root = ET.fromstring(text)
    declared = {e.text for tag in ("depend", "exec_depend") for e in root.iter(tag)}
    comments = " ".join(text.split("<!--")[1:])
    for name in sorted(imports_of(package)):
        if name in ROSDEP_KEYS:
            assert ROSDEP_KEYS[name] in declared, f"{package} imports {name}: declare {ROSDEP_KEYS[name]}"
        elif name in ROS_PACKAGES:
            assert name in declared, f"{package} imports {name}: declare it"
        else:
            assert name in PYPI_WITHOUT_KEY, f"{package} imports {name}: unknown dependency, add it here and there"
            assert PYPI_WITHOUT_KEY[name] in comments, f"{package} imports {name}: name {PYPI_WITHOUT_KEY[name]}"


def test_license_file_matches_the_packages() -> None:
    licence = (REPO / "LICENSE").read_text(encoding="utf-8")
    assert licence.lstrip().startswith("Apache License") and "Version 2.0, January 2004" in licence
    assert "END OF TERMS AND CONDITIONS" in licence
    for package in PACKAGES:
        assert ET.fromstring((REPO / package / "package.xml").read_text()).findtext("license") == "Apache-2.0"
        assert 'license="Apache-2.0"' in (REPO / package / "setup.py").read_text()
