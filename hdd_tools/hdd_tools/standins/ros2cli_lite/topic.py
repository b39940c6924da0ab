"""`ros2 topic list|info|echo|hz` without ros2cli, printing what ros2topic (Jazzy) prints.

`list` and `info` ask the graph (through the daemon when it runs, strategy.py); `echo` and `hz` subscribe and
stream until Ctrl-C (or `echo --once`), always on their own node (topic_stream.py).
Exit codes as ros2cli: 0 success; 1 with the message on stderr (`Unknown topic '/x'`, a bad type); 2 argparse
errors and Ctrl-C.
"""
from __future__ import annotations

import argparse

from hdd_tools.standins.topic_names import topic_is_hidden
from hdd_tools.standins.ros2cli_lite.strategy import add_strategy_arguments, verb_parsers

VERBS = {
    "echo": "Output messages from a topic",
    "hz": "Print the average receiving rate to screen",
    "info": "Print information about a topic",
    "list": "Output a list of available topics",
}
DIRECT_VERBS = ("echo", "hz")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value <= 0:
        raise argparse.ArgumentTypeError("value must be a positive integer")
    return value


def _unsigned_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError("value must be non-negative integer")
    return value


def _qos_arguments(parser: argparse.ArgumentParser) -> None:
    """ros2topic's add_qos_arguments (subscription side)."""
    parser.add_argument("--qos-profile", choices=["unknown", "system_default", "sensor_data", "services_default",
                                                  "parameters", "parameter_events", "action_status_default"],
                        default="sensor_data", help="Quality of service preset profile to subscribe with "
                        "(default: %(default)s)")
    parser.add_argument("--qos-depth", metavar="N", type=int, default=-1,
                        help="Queue size setting to subscribe with (overrides depth value of --qos-profile option)")
    parser.add_argument("--qos-history", choices=["system_default", "keep_last", "keep_all", "unknown"],
                        help="History of samples setting to subscribe with (overrides history value of "
                        "--qos-profile option, default: keep_last)")
    parser.add_argument("--qos-reliability", choices=["system_default", "reliable", "best_effort", "unknown"],
                        help="Quality of service reliability setting to subscribe with (overrides reliability "
                        "value of --qos-profile option, default: Automatically match existing publishers)")
    parser.add_argument("--qos-durability", choices=["system_default", "transient_local", "volatile", "unknown"],
                        help="Quality of service durability setting to subscribe with (overrides durability "
                        "value of --qos-profile option, default: Automatically match existing publishers)")


def build_parser() -> argparse.ArgumentParser:
    parser, verb = verb_parsers("topic", VERBS)

    p = verb["list"]
    add_strategy_arguments(p)
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the topic type")
    p.add_argument("-c", "--count-topics", action="store_true", help="Only display the number of topics discovered")
    p.add_argument("--include-hidden-topics", action="store_true", help="Consider hidden topics as well")
    p.add_argument("-v", "--verbose", action="store_true", help="List full details about each topic")

    p = verb["info"]
    add_strategy_arguments(p)
    p.add_argument("topic_name", help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="Prints detailed information like the node name, node namespace, topic type, topic type "
                   "hash, GUID, and QoS Profile of the publishers and subscribers to this topic")

    p = verb["echo"]
    add_strategy_arguments(p)
    _qos_arguments(p)
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("message_type", nargs="?", help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    p.add_argument("--csv", action="store_true",
                   help="Output all recursive fields separated by commas (e.g. for plotting)")
    p.add_argument("--field", type=str, default=None,
                   help="Echo a selected field of a message. Use '.' to select sub-fields. For example, to echo "
                   "the position field of a nav_msgs/msg/Odometry message: 'ros2 topic echo /odom --field "
                   "pose.pose.position'")
    p.add_argument("--full-length", "-f", action="store_true",
                   help="Output all elements for arrays, bytes, and string with a length > '--truncate-length', "
                   "by default they are truncated after '--truncate-length' elements with '...'")
    p.add_argument("--truncate-length", "-l", type=_unsigned_int, default=128,
                   help="The length to truncate arrays, bytes, and string to (default: %(default)s)")
    p.add_argument("--flow-style", action="store_true", help="Print collections in the block style (not available "
                   "with csv format)")
    p.add_argument("--once", action="store_true", help="Print the first message received and then exit.")

    p = verb["hz"]
    p.description = ("Print the average receiving rate to screen.\n\nnote:\n  This rate reflects the receiving "
                     "rate on subscription, which might be affected by platform resources and QoS configuration, "
                     "and may not exactly match the publisher's rate.")
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    add_strategy_arguments(p)
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("--window", "-w", dest="window_size", type=_positive_int, default=10000, metavar="WINDOW",
                   help="window size, in # of messages, for calculating rate (default: %(default)s)")
    p.add_argument("--filter", dest="filter_expr", default=None, metavar="EXPR",
                   help="only measure messages matching the specified Python expression")
    p.add_argument("--wall-time", dest="use_wtime", default=False, action="store_true",
                   help="calculates rate using wall time which can be helpful when clock is not published during "
                   "simulation")
    return parser


def topic_names_and_types(node, include_hidden: bool) -> list[tuple[str, list[str]]]:  # rclpy Node
    return sorted((name, list(types)) for name, types in node.get_topic_names_and_types()
                  if include_hidden or not topic_is_hidden(name))


def verb_list(cli, args) -> int:
    cli.wait_discovered(args.spin_time)
    node = cli.node
    found = topic_names_and_types(node, args.include_hidden_topics)
    if args.count_topics:
        print(len(found))
        return 0
    if args.verbose:
        for publishers in (True, False):
            print("\n" + ("Published" if publishers else "Subscribed") + " topics:")
            for name, types in found:
                count = node.count_publishers(name) if publishers else node.count_subscribers(name)
                if count:
                    kind = "publisher" if publishers else "subscriber"
                    print(f" * {name} [{', '.join(types)}] {count} {kind}{'s' if count > 1 else ''}")
        return 0
    for name, types in found:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def verb_info(cli, args) -> int:
    from hdd_tools.standins.ros2cli_lite.param_api import CliError

    cli.wait_discovered(args.spin_time)
    node = cli.node
    types = dict(topic_names_and_types(node, include_hidden=True)).get(args.topic_name)
    if types is None:
        raise CliError(f"Unknown topic '{args.topic_name}'")
    end = "\n\n" if args.verbose else "\n"
    print(f"Type: {types[0] if len(types) == 1 else types}", end=end)
    print(f"Publisher count: {node.count_publishers(args.topic_name)}", end=end)
    if args.verbose:
        for info in node.get_publishers_info_by_topic(args.topic_name):
            print(info, end=end)
    print(f"Subscription count: {node.count_subscribers(args.topic_name)}", end=end)
    if args.verbose:
        for info in node.get_subscriptions_info_by_topic(args.topic_name):
            print(info, end=end)
    return 0


def run(cli, args) -> int:
    """Run the parsed verb on a CLI node (direct or in the daemon); CliError for a user-facing failure."""
    if args._verb in DIRECT_VERBS:
        from hdd_tools.standins.ros2cli_lite import topic_stream

        return getattr(topic_stream, f"verb_{args._verb}")(cli, args)
    return globals()[f"verb_{args._verb}"](cli, args)


def main(argv: list[str]) -> int:
    from hdd_tools.standins.ros2cli_lite.strategy import verb_main

    return verb_main(__name__, build_parser(), argv)
