"""Entry point: `python -m hdd_tools.standins.ros2cli_lite VERB ...`, installed as `ros2` where ros2cli is absent."""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import signal
import sys

# verb -> (module, one-line help); modules are imported only when used, to keep `ros2 run` start-up short.
VERBS: dict[str, tuple[str, str]] = {
    "run": ("hdd_tools.standins.ros2cli_lite.run", "Run a package specific executable"),
    "bag": ("hdd_tools.standins.ros2cli_lite.bag", "Various rosbag related sub-commands"),
    "param": ("hdd_tools.standins.ros2cli_lite.param", "Various param related sub-commands"),
    "action": ("hdd_tools.standins.ros2cli_lite.action", "Various action related sub-commands"),
    "topic": ("hdd_tools.standins.ros2cli_lite.topic", "Various topic related sub-commands"),
    "node": ("hdd_tools.standins.ros2cli_lite.node", "Various node related sub-commands"),
    "daemon": ("hdd_tools.standins.ros2cli_lite.daemon", "Various daemon related sub-commands"),
    "lifecycle": ("hdd_tools.standins.ros2cli_lite.lifecycle", "Various lifecycle related sub-commands"),
}


def _real_ros2cli() -> bool:
    return importlib.util.find_spec("ros2cli") is not None


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    from hdd_common.node_cli import dump_stacks_on_sigusr1

    dump_stacks_on_sigusr1()
    # A process started with SIGINT ignored (a shell's background job, some CI harnesses) keeps it ignored in
    # Python, and `ros2 topic hz` then never ends on SIGINT (seen in every stress run). The real ros2 installs
    # rclpy's signal handlers, which take SIGINT whatever the inherited disposition: so do we.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    if _real_ros2cli() and not os.environ.get("HDD_FORCE_ROS2CLI_LITE"):
        from ros2cli.cli import main as real_main  # the real tool wins wherever it exists

        sys.argv = ["ros2", *argv]
        return real_main()
    parser = argparse.ArgumentParser(
        prog="ros2",
        description="ros2 is an extensible command-line tool for ROS 2 "
        f"(this project's subset: {', '.join(VERBS)}).",
    )
    sub = parser.add_subparsers(title="Commands", dest="_verb", metavar="")
    for name, (_, help_text) in VERBS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    if not argv or argv[0] not in VERBS:
        args = parser.parse_args(argv)  # prints usage / error for unknown verbs like ros2cli
        parser.print_help()
        return 0 if args._verb else 1
    module = importlib.import_module(VERBS[argv[0]][0])
    return module.main(argv[1:])


if __name__ == "__main__":
    exit_code = main()
    if "rclpy" in sys.modules:  # a verb that started ROS: end as the nodes do (ros_runtime.end_process)
        from hdd_common.ros.ros_runtime import end_process

        end_process(int(exit_code or 0))
    sys.exit(exit_code)
