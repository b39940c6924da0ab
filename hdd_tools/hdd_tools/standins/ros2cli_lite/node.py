"""`ros2 node list|info` without ros2cli, printing what ros2node (Jazzy) prints; through the daemon when it runs.

Exit codes as ros2cli: 0 success; 1 with `Unable to find node '/x'` on stderr; 2 argparse errors and Ctrl-C.
"""
from __future__ import annotations

import argparse
import sys

from hdd_tools.standins.topic_names import topic_is_hidden
from hdd_tools.standins.ros2cli_lite.strategy import add_strategy_arguments, verb_parsers

VERBS = {
    "info": "Output information about a node",
    "list": "Output a list of available nodes",
}
INFO_NONUNIQUE_WARNING_TEMPLATE = (
    "WARNING: There are {num_nodes} nodes in the graph with the exact name \"{node_name}\". You are seeing "
    "information about only one of them.")


def build_parser() -> argparse.ArgumentParser:
    parser, verb = verb_parsers("node", VERBS)
    p = verb["list"]
    add_strategy_arguments(p)
    p.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    p.add_argument("-c", "--count-nodes", action="store_true", help="Only display the number of nodes discovered")
    p = verb["info"]
    add_strategy_arguments(p)
    p.add_argument("node_name", help="Fully qualified node name to request information")
    p.add_argument("--include-hidden", action="store_true",
                   help="Display hidden topics, services, and actions as well")
    return parser


def verb_list(cli, args) -> int:
    from hdd_tools.standins.ros2cli_lite.param_api import get_node_names

    cli.wait_discovered(args.spin_time)
    names = get_node_names(cli.node, include_hidden_nodes=args.all)
    if args.count_nodes:
        print(len(names))
    elif names:
        print(*sorted(n.full_name for n in names), sep="\n")
    return 0


def _print_names_and_types(names_and_types: list[tuple[str, list[str]]], include_hidden: bool) -> None:
    # An empty section prints an empty line, as ros2node's print(*[], sep='\n') does.
    print(*["    " + name + ": " + ", ".join(types) for name, types in names_and_types
            if include_hidden or not topic_is_hidden(name)], sep="\n")


def verb_info(cli, args) -> int:
    from rclpy.action.graph import (get_action_client_names_and_types_by_node,
                                    get_action_server_names_and_types_by_node)

    from hdd_tools.standins.ros2cli_lite.param_api import (CliError, get_absolute_node_name, get_node_names,
                                                           parse_node_name)

    cli.wait_discovered(args.spin_time)
    node = cli.node
    full_name = get_absolute_node_name(args.node_name)
    count = [n.full_name for n in get_node_names(node, include_hidden_nodes=args.include_hidden)].count(full_name)
    if count == 0:
        raise CliError(f"Unable to find node '{args.node_name}'")
    if count > 1:
        print(INFO_NONUNIQUE_WARNING_TEMPLATE.format(num_nodes=count, node_name=full_name), file=sys.stderr)
    remote = parse_node_name(full_name)
    print(full_name)
    sections = (
        ("Subscribers", node.get_subscriber_names_and_types_by_node),
        ("Publishers", node.get_publisher_names_and_types_by_node),
        ("Service Servers", node.get_service_names_and_types_by_node),
        ("Service Clients", node.get_client_names_and_types_by_node),
        ("Action Servers", lambda n, ns: get_action_server_names_and_types_by_node(node, n, ns)),
        ("Action Clients", lambda n, ns: get_action_client_names_and_types_by_node(node, n, ns)),
    )
    for title, query in sections:
        print(f"  {title}:")
        _print_names_and_types(sorted(query(remote.name, remote.namespace)), args.include_hidden)
    return 0


def run(cli, args) -> int:
    """Run the parsed verb on a CLI node (direct or in the daemon); CliError for a user-facing failure."""
    return globals()[f"verb_{args._verb}"](cli, args)


def main(argv: list[str]) -> int:
    from hdd_tools.standins.ros2cli_lite.strategy import verb_main

    return verb_main(__name__, build_parser(), argv)
