"""`ros2 --help` (our ros2cli_lite) names every verb it has, in its description and its command list."""
from __future__ import annotations

import os
import subprocess
import sys

from hdd_tools.standins.ros2cli_lite.__main__ import VERBS


def test_help_names_every_verb() -> None:
    result = subprocess.run([sys.executable, "-m", "hdd_tools.standins.ros2cli_lite", "--help"], capture_output=True,
                            text=True, timeout=60, env=dict(os.environ, HDD_FORCE_ROS2CLI_LITE="1"))
    assert result.returncode == 0, result.stderr
    assert {"run", "bag", "param", "action", "topic", "node", "daemon"} <= set(VERBS)
    description = " ".join(result.stdout.split()).split("subset: ", 1)[1].split(")", 1)[0]
    assert description.split(", ") == list(VERBS)
    commands = result.stdout.split("Commands:", 1)[1].splitlines()
    # A verb's line is indented by 4; argparse wraps the help of a long verb name onto a deeper-indented line.
    verb_lines = [line for line in commands if line.startswith("    ") and not line.startswith("     ")]
    assert [line.split()[0] for line in verb_lines] == list(VERBS)
