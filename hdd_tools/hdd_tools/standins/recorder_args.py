"""The command line of the recorder (`ros2 bag record`, recorder_node): rosbag2 Jazzy's options this stand-in
implements, and the project's own (--expect-samples, --serve). No rclpy import here."""
from __future__ import annotations

import argparse
import re


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="ros2 bag record", description="Record ROS data to a bag (MCAP)",
        epilog="ROS arguments go after --ros-args. SIGINT/SIGTERM: what already arrived is written, then the bag "
        "is finalised (summary, metadata.yaml). Exit codes: 0 recorded (stopped by a signal, or --expect-samples "
        "reached); 2 bad argument or unusable output directory; 3 the filesystem is full (recording stopped, a "
        "disk_full fault event published, the bag closed as far as space allows).")
    parser.add_argument("topics", nargs="*", help="Space-delimited list of topics to record.")
    parser.add_argument("-a", "--all", action="store_true", help="Record all topics (hidden ones excluded).")
    parser.add_argument("--include-hidden-topics", action="store_true",
                        help="Discover and record hidden topics as well (a name token starting with '_', e.g. an "
                        "action's /<action>/_action/feedback and /_action/status), as rosbag2 Jazzy's flag.")
    parser.add_argument("-x", "--exclude-regex", metavar="REGEX",
                        help="Exclude topics containing a match of this regular expression (applied on top of -a "
                        "or the topics given), as rosbag2 Jazzy's flag.")
    parser.add_argument("--exclude-topics", nargs="+", default=[], metavar="TOPIC",
                        help="Exclude these topics (applied on top of -a or the topics given).")
    parser.add_argument("-o", "--output", help="Destination of the bagfile to create, defaults to a timestamped "
                        "folder in the current directory (rosbag2_YYYY_MM_DD-HH_MM_SS).")
    parser.add_argument("-s", "--storage", default="mcap", choices=["mcap"], help="Storage identifier (%(default)s).")
    parser.add_argument("--custom-data", nargs="*", default=[], metavar="KEY=VALUE",
                        help="Store the custom data in metadata.yaml under custom_data.")
    parser.add_argument("--run-info", help="JSON file of run information (string map) stored in the bag.")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="Use the simulated time of /clock as the log time of each message.")
    parser.add_argument("--compression-format", choices=["", "zstd", "lz4"], default="",
                        help="MCAP chunk compression (default none, like rosbag2).")
    parser.add_argument("--executor", choices=["events", "single_threaded"], default="events",
                        help="rclpy executor (%(default)s)")
    parser.add_argument("--expect-samples", type=int, default=0, metavar="N",
                        help="(this project) stop by itself once each loop topic has N messages, so that "
                        "nothing still in flight is cut off; start-up parameter declarations are not recorded")
    parser.add_argument("--max-cache-size", type=int, default=0, help="Accepted for compatibility; ignored.")
    parser.add_argument("--serve", action="store_true",
                        help="(this project) record one bag after another, each opened by a JSON line on stdin "
                        "(output, run_info, expect_samples) and answered on stdout (bag_switch.py); no -o")
    args = parser.parse_args(argv)
    if not args.all and not args.topics:
        parser.error("Need to specify one of --all or topics")
    if args.serve and (args.output or args.custom_data or args.run_info or args.expect_samples):
        parser.error("--serve takes the output, run information and expected samples of each bag from stdin")
    if args.exclude_regex is not None:
        try:
            args.exclude_pattern = re.compile(args.exclude_regex)
        except re.error as exc:
            parser.error(f"--exclude-regex {args.exclude_regex!r}: {exc}")
    else:
        args.exclude_pattern = None
    for item in args.custom_data:
        if "=" not in item:
            parser.error(f"--custom-data expects KEY=VALUE, got {item!r}")
    return args
