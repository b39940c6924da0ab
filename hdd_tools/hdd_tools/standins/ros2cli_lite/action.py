"""`ros2 action list | info | send_goal` without ros2cli, printing what ros2action (Jazzy) prints.

`list` and `info` read the graph (rclpy.action.graph) through the daemon as `ros2 topic list` does (strategy.py;
`--no-daemon`: on a node of their own, once its discovery settled); `send_goal` sends one goal with
rclpy.action.ActionClient, always on its own node. Messages print as `field: value` lines (rosidl_runtime_py's YAML
writer is not among the wheels; the project's actions have flat messages). Exit codes as ros2cli: 0, 1 with the
message on stderr (unknown type, bad goal values, no server), 2 for usage errors and Ctrl-C.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import time

import yaml

from hdd_tools.standins.ros2cli_lite.strategy import add_strategy_arguments, verb_parsers

VERBS = {
    "info": "Print information about an action",
    "list": "Output a list of action names",
    "send_goal": "Send an action goal",
}


DIRECT_VERBS = ("send_goal",)


def build_parser() -> argparse.ArgumentParser:
    parser, verb = verb_parsers("action", VERBS)
    for p in verb.values():
        add_strategy_arguments(p)
    verb["list"].add_argument("-t", "--show-types", action="store_true", help="Additionally show the action type")
    verb["list"].add_argument("-c", "--count-actions", action="store_true", help="Only display the number of actions")
    verb["info"].add_argument("action_name", help="Name of the ROS action to get info (e.g. '/hdd/seek')")
    verb["info"].add_argument("-t", "--show-types", action="store_true", help="Additionally show the action type")
    verb["info"].add_argument("-c", "--count", action="store_true", help="Only display the number of clients/servers")
    p = verb["send_goal"]
    p.add_argument("action_name", help="Name of the ROS action (e.g. '/hdd/seek')")
    p.add_argument("action_type", help="Type of the ROS action (e.g. 'hdd_interfaces/action/Seek')")
    p.add_argument("goal", help="Goal request values in YAML format (e.g. '{target_track: 100}')")
    p.add_argument("-f", "--feedback", action="store_true", help="Echo feedback messages for the goal")
    return parser


def _fields(msg: object, indent: str = "") -> str:
    return "\n".join(f"{indent}{name}: {getattr(msg, name)}" for name in msg.get_fields_and_field_types())  # type: ignore[attr-defined]


def _action_class(type_name: str):
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "action":
        raise ValueError(f"The passed action type is invalid: {type_name!r} (expected pkg/action/Name)")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.action"), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f"The passed action type is invalid: {type_name!r}") from None


def _goal(cls, text: str):
    values = yaml.safe_load(text) if text.strip() else {}
    values = {} if values is None else values
    if not isinstance(values, dict):
        raise ValueError(f"The passed value needs to be a dictionary in YAML format, got {text!r}")
    goal = cls.Goal()
    for name, value in values.items():
        if name not in goal.get_fields_and_field_types():
            raise ValueError(f"Goal of {cls.__name__} has no field {name!r}")
        kind = goal.get_fields_and_field_types()[name]
        value = _checked(name, kind, value)
        setattr(goal, name, value)
    return goal


def _checked(name: str, kind: str, value: object) -> object:
    """The value for a scalar field of ROS type ``kind`` (Jazzy's generated setters check nothing unless
    ROS_PYTHON_CHECK_FIELDS is set)."""
    integer = kind.startswith(("int", "uint"))
    if kind == "boolean":
        ok = isinstance(value, bool)
    elif integer:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind in ("float32", "float64", "double", "float"):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value  # type: ignore[arg-type]
    elif kind == "string":
        ok = isinstance(value, str)
    else:
        raise ValueError(f"Goal field {name!r}: type {kind} is not supported here")
    if not ok:
        raise ValueError(f"Goal field {name!r} ({kind}): invalid value {value!r}")
    return value


def verb_list(cli, args) -> int:
    from rclpy.action import get_action_names_and_types

    cli.wait_discovered(args.spin_time)
    actions = sorted(get_action_names_and_types(cli.node))
    if args.count_actions:
        print(len(actions))
        return 0
    for name, types in actions:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def verb_info(cli, args) -> int:
    cli.wait_discovered(args.spin_time)
    clients, servers = _endpoints(cli.node, args.action_name)
    print(f"Action: {args.action_name}")
    for title, found in (("Action clients", clients), ("Action servers", servers)):
        print(f"{title}: {len(found)}")
        if not args.count:
            for full, types in found:
                print(f"    {full} [{', '.join(types)}]" if args.show_types else f"    {full}")
    return 0


def _endpoints(node, action_name: str):
    from rclpy.action.graph import (get_action_client_names_and_types_by_node,
                                    get_action_server_names_and_types_by_node)

    clients, servers = [], []
    for name, namespace in node.get_node_names_and_namespaces():
        full = (namespace.rstrip("/") + "/" + name) if namespace != "/" else "/" + name
        for found, lister in ((clients, get_action_client_names_and_types_by_node),
                              (servers, get_action_server_names_and_types_by_node)):
            for action, types in lister(node, name, namespace):
                if action == action_name:
                    found.append((full, types))
    return clients, servers


def _send_goal(node, args) -> int:
    import rclpy
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient

    cls = _action_class(args.action_type)
    goal = _goal(cls, args.goal)
    client = ActionClient(node, cls, args.action_name)
    print("Waiting for an action server to become available...")
    while not client.wait_for_server(timeout_sec=1.0):
        if not rclpy.ok():
            return 2
    print("Sending goal:\n" + _fields(goal, "     ") + "\n")
    feedback = None
    if args.feedback:
        feedback = lambda msg: print("Feedback:\n" + _fields(msg.feedback, "    ") + "\n")  # noqa: E731
    future = client.send_goal_async(goal, feedback_callback=feedback)
    rclpy.spin_until_future_complete(node, future)
    handle = future.result()
    if handle is None:
        raise RuntimeError(f"Exception while sending goal: {future.exception()!r}")
    if not handle.accepted:
        print("Goal was rejected.")
        return 0
    print(f"Goal accepted with ID: {bytes(handle.goal_id.uuid).hex()}\n")
    result_future = handle.get_result_async()
    rclpy.spin_until_future_complete(node, result_future)
    answer = result_future.result()
    print("Result:\n" + _fields(answer.result, "    ") + "\n")
    names = {v: k[len("STATUS_"):] for k, v in vars(GoalStatus).items() if k.startswith("STATUS_")}
    print(f"Goal finished with status: {names.get(answer.status, answer.status)}")
    return 0


def run(cli, args) -> int:
    """Run `list` or `info` on a CLI node (direct or in the daemon)."""
    return {"list": verb_list, "info": verb_info}[args._verb](cli, args)


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args._verb:
        parser.print_help()
        return 0
    if args._verb != "send_goal":
        from hdd_tools.standins.ros2cli_lite.strategy import run_verb

        return run_verb(__name__, argv, args)
    try:  # check the type and values before touching ROS
        _goal(_action_class(args.action_type), args.goal)
    except (ValueError, yaml.YAMLError) as exc:
        print(str(exc).splitlines()[0], file=sys.stderr)
        return 1
    import rclpy

    rclpy.init()
    try:
        node = rclpy.create_node(f"_ros2cli_lite_action_{os.getpid()}")
        deadline = time.monotonic() + (args.spin_time or 0.0)  # then wait_for_server waits for the server
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        return _send_goal(node, args)
    except KeyboardInterrupt:
        return 2
    except RuntimeError as exc:
        print(exc, file=sys.stderr)
        return 1
    finally:
        rclpy.try_shutdown()
