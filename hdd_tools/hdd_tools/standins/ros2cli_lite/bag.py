"""`ros2 bag <verb>`, after ros2bag: `info`, `play`, `record`, `reindex` on our MCAP bags (no rosbag2 on this machine).

Each verb module is imported only when used (rclpy's import is slow; `info` needs no rclpy at all):
- info   -> hdd_tools.bag.info.main
- play   -> hdd_tools.standins.player_node.main
- record -> hdd_tools.standins.recorder_node.main
- reindex -> hdd_tools.bag.reindex.main (rebuilds a recorder-killed bag from its complete chunks)
"""
from __future__ import annotations

import argparse
import importlib
import sys

# verb -> (module, one-line help as ros2bag prints it)
BAG_VERBS: dict[str, tuple[str, str]] = {
    "info": ("hdd_tools.bag.info", "Print information about a bag to the screen"),
    "play": ("hdd_tools.standins.player_node", "Play back ROS data from a bag"),
    "record": ("hdd_tools.standins.recorder_node", "Record ROS data to a bag"),
    "reindex": ("hdd_tools.bag.reindex", "Reconstruct metadata file for a bag"),
}


def _parser() -> argparse.ArgumentParser:
    """The `ros2 bag` parser laid out like ros2cli's add_subparsers (command list as the group description)."""
    parser = argparse.ArgumentParser(
        prog="ros2 bag",
        description="Various rosbag related sub-commands",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    width = max(len(name) for name in BAG_VERBS)
    listing = "".join(f"{name.ljust(width)}  {help_text}\n" for name, (_, help_text) in sorted(BAG_VERBS.items()))
    sub = parser.add_subparsers(
        title="Commands", description=listing, dest="_verb",
        metavar="Call `ros2 bag <command> -h` for more detailed usage.",
    )
    for name in BAG_VERBS:
        sub.add_parser(name, add_help=False)
    return parser


def main(argv: list[str]) -> int:
    argv = list(argv)
    parser = _parser()
    if not argv or argv[0] not in BAG_VERBS:
        args = parser.parse_args(argv)  # -h prints help (exit 0); an unknown verb: usage + error (exit 2)
        parser.print_help()  # no verb given: help, exit 0 as ros2bag does
        return 0 if args._verb is None else 1
    module_name = BAG_VERBS[argv[0]][0]
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        print(f"ros2 bag {argv[0]}: error: cannot load {module_name}: {exc}", file=sys.stderr)
        return 1
    code = module.main(argv[1:])
    return int(code or 0)
