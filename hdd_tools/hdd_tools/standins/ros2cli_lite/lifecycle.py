"""`ros2 lifecycle nodes|list|get|set` without ros2cli, printing what ros2lifecycle (Jazzy) prints.

A managed node is one that serves `<node>/get_state` of type lifecycle_msgs/srv/GetState (ros2lifecycle.api). The
verbs call the node's standard lifecycle services: get_state, get_available_transitions, get_transition_graph and
change_state. Exit codes as ros2cli: 0 success; 1 with the message on stderr (`Node not found`, an unknown
transition with the available ones, a service that does not answer); 2 argparse errors.
"""
from __future__ import annotations

import argparse
import sys
import threading
import time

from hdd_tools.standins.ros2cli_lite.param_api import CliError, get_absolute_node_name, get_node_names
from hdd_tools.standins.ros2cli_lite.strategy import add_strategy_arguments, verb_parsers

VERBS = {
    "get": "Get lifecycle state for one or more nodes",
    "list": "Output a list of available transitions",
    "nodes": "Output a list of nodes with lifecycle",
    "set": "Trigger lifecycle state transition",
}
GET_STATE_TYPE = "lifecycle_msgs/srv/GetState"
NAMED_NODE_DISCOVERY = 5.0  # s: how long a direct call looks for a node it was given by name (a fresh participant)
SERVICE_TIMEOUT = 10.0  # s: a lifecycle service that does not answer within this long is reported
GRAPH_SETTLED = 0.5  # s: without a node name, the graph is taken as discovered once unchanged for this long


def build_parser() -> argparse.ArgumentParser:
    parser, verb = verb_parsers("lifecycle", VERBS)
    for name in ("nodes",):
        p = verb[name]
        add_strategy_arguments(p)
        p.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
        p.add_argument("-c", "--count-nodes", action="store_true", help="Only display the number of nodes discovered")
    p = verb["get"]
    add_strategy_arguments(p)
    p.add_argument("node_name", nargs="?", help="Name of the ROS node")
    p.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    p = verb["list"]
    add_strategy_arguments(p)
    p.add_argument("node_name", help="Name of the ROS node")
    p.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    p.add_argument("-a", "--all", action="store_true", help="Display all existing transitions")
    p = verb["set"]
    add_strategy_arguments(p)
    p.add_argument("node_name", help="Name of the ROS node")
    p.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    p.add_argument("transition", help="The lifecycle transition")
    return parser


def lifecycle_node_names(node, include_hidden_nodes: bool = False) -> list[str]:
    """Full names of the managed nodes on the graph (ros2lifecycle.api.get_node_names)."""
    services = dict(node.get_service_names_and_types())
    return sorted({n.full_name for n in get_node_names(node, include_hidden_nodes)
                   if GET_STATE_TYPE in services.get(f"{n.full_name}/get_state", ())})


def _find(cli, name: str | None, include_hidden: bool, spin_time: float) -> list[str]:
    """The managed nodes, after ros2cli's discovery spin. Then looked for a little longer (a direct call's fresh
    participant, or the daemon's graph, may not have discovered everything yet): until a node asked for by name is
    there, or, without a name, until the graph's nodes and services have not changed for GRAPH_SETTLED (a node's
    services are discovered one by one, its lifecycle ones after its parameter ones)."""
    cli.wait_discovered(spin_time)
    deadline = time.monotonic() + NAMED_NODE_DISCOVERY
    last, since = None, time.monotonic()
    while True:
        names = lifecycle_node_names(cli.node, include_hidden)
        if name is not None:
            if name in names or time.monotonic() >= deadline:
                return names
        else:
            graph = (tuple(sorted(cli.node.get_node_names_and_namespaces())),
                     tuple(sorted(n for n, _t in cli.node.get_service_names_and_types())))
            if graph != last:
                last, since = graph, time.monotonic()
            elif time.monotonic() - since >= GRAPH_SETTLED or time.monotonic() >= deadline:
                return names
        time.sleep(0.05)


def _call(cli, srv_type, service: str, request):
    """One service call from the CLI node (spun in its own thread); CliError when it does not answer."""
    client = cli.node.create_client(srv_type, service)
    try:
        deadline = time.monotonic() + SERVICE_TIMEOUT
        while not client.service_is_ready():
            if time.monotonic() >= deadline:
                raise CliError(f"Exception while calling service of node '{service.rsplit('/', 1)[0]}': "
                               f"{service} is not available")
            time.sleep(0.005)
        future = client.call_async(request)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(max(deadline - time.monotonic(), 1.0)):
            future.cancel()
            raise CliError(f"Exception while calling service of node '{service.rsplit('/', 1)[0]}': no response "
                           f"within {SERVICE_TIMEOUT:g} s")
        if future.result() is None:
            raise CliError(f"Exception while calling service of node '{service.rsplit('/', 1)[0]}': "
                           f"{future.exception()}")
        return future.result()
    finally:
        cli.node.destroy_client(client)


def _transitions(cli, node_name: str, graph: bool = False) -> list:
    from lifecycle_msgs.srv import GetAvailableTransitions

    service = f"{node_name}/{'get_transition_graph' if graph else 'get_available_transitions'}"
    return list(_call(cli, GetAvailableTransitions, service, GetAvailableTransitions.Request()).available_transitions)


def verb_nodes(cli, args) -> int:
    names = _find(cli, None, args.all, args.spin_time)
    if args.count_nodes:
        print(len(names))
    elif names:
        print(*names, sep="\n")
    return 0


def verb_get(cli, args) -> int:
    from lifecycle_msgs.srv import GetState

    wanted = get_absolute_node_name(args.node_name)
    names = _find(cli, wanted, args.include_hidden_nodes, args.spin_time)
    if wanted is not None:
        if wanted not in names:
            raise CliError("Node not found")
        names = [wanted]
    states = {}
    for name in names:
        try:
            states[name] = _call(cli, GetState, f"{name}/get_state", GetState.Request()).current_state
        except CliError as exc:
            if wanted is not None:
                raise
            print(exc, file=sys.stderr)
    for name in sorted(states):
        prefix = "" if wanted is not None else f"{name}: "
        print(f"{prefix}{states[name].label} [{states[name].id}]")
    return 0


def _existing_node(cli, args) -> str:
    """The absolute name of the node the verb names; CliError "Node not found" when the graph has no such node."""
    name = get_absolute_node_name(args.node_name)
    if name not in _find(cli, name, args.include_hidden_nodes, args.spin_time):
        raise CliError("Node not found")
    return name


def verb_list(cli, args) -> int:
    name = _existing_node(cli, args)
    for t in _transitions(cli, name, graph=args.all):
        print(f"- {t.transition.label} [{t.transition.id}]\n\tStart: {t.start_state.label}\n\tGoal: {t.goal_state.label}")
    return 0


def verb_set(cli, args) -> int:
    from lifecycle_msgs.srv import ChangeState

    name = _existing_node(cli, args)
    transitions = _transitions(cli, name)
    chosen = next((t.transition for t in transitions if t.transition.label == args.transition), None)
    if chosen is None:
        chosen = next((t.transition for t in transitions if str(t.transition.id) == args.transition), None)
    if chosen is None:
        raise CliError("Unknown transition requested, available ones are:"
                       + "".join(f"\n- {t.transition.label} [{t.transition.id}]" for t in transitions))
    request = ChangeState.Request()
    request.transition = chosen
    if _call(cli, ChangeState, f"{name}/change_state", request).success:
        print("Transitioning successful")
        return 0
    print("Transitioning failed", file=sys.stderr)
    return 1


def run(cli, args) -> int:
    """Run the parsed verb on a CLI node (direct or in the daemon); CliError for a user-facing failure."""
    return globals()[f"verb_{args._verb}"](cli, args)


def main(argv: list[str]) -> int:
    from hdd_tools.standins.ros2cli_lite.strategy import verb_main

    return verb_main(__name__, build_parser(), argv)
