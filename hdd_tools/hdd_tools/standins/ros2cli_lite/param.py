"""`ros2 param VERB ...` without ros2cli: list, get, set, describe, dump, load, delete, printing what ros2param (Jazzy)
prints. Each call runs in the ros2cli_lite daemon when one is running (daemon.py; the first call spawns it), else on
a short-lived hidden node (strategy.py); it waits for the target node to appear in the graph and calls its standard
parameter services (param_api.py).

Exit codes as ros2cli: 0 on success; 1 with the message on stderr where ros2param's verb returns a string or raises
RuntimeError (`Node not found`, `Parameter not set`, unreachable services); argparse usage errors exit 2; Ctrl-C
returns 2 (ros2cli's `rc = signal.SIGINT`). Like ros2param, a set/load/delete that the node *refuses* prints
`Setting parameter failed: <reason>` (etc.) on stderr and still exits 0.
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import time

from hdd_tools.standins.ros2cli_lite.strategy import add_strategy_arguments, verb_main, verb_parsers

VERBS = {
    "delete": "Delete parameter",
    "describe": "Show descriptive information about declared parameters",
    "dump": "Show all of the parameters of a node in a YAML file format",
    "get": "Get parameter",
    "list": "Output a list of available parameters",
    "load": "Load parameter file for a node",
    "set": "Set parameter",
}
PARAMETER_SEPARATOR_STRING = "."  # rclpy.parameter.PARAMETER_SEPARATOR_STRING


def _common(parser: argparse.ArgumentParser, *, node: str | None = "required", timeout: bool = True) -> None:
    """ros2cli.node.strategy.add_arguments + the node_name / --include-hidden-nodes / --timeout every verb has."""
    add_strategy_arguments(parser)
    if node == "required":
        parser.add_argument("node_name", help="Name of the ROS node")
    elif node == "optional":
        parser.add_argument("node_name", nargs="?", help="Name of the ROS node")
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    if timeout:
        parser.add_argument("--timeout", metavar="N", type=int, default=5,
                            help="Wait for N seconds until node becomes available (default %(default)s sec)")
    parser.add_argument("--service-timeout", metavar="N", type=float, default=10.0,
                        help="Maximum time to wait for service response in seconds (default %(default)s sec)")


def build_parser() -> argparse.ArgumentParser:
    parser, verb = verb_parsers("param", VERBS)

    p = verb["list"]
    _common(p, node="optional")
    p.add_argument("--param-prefixes", nargs="+", default=[], help="Only list parameters with the provided prefixes")
    p.add_argument("--param-type", action="store_true", help="Print parameter types with parameter names")
    p.add_argument("--filter", metavar="filter_string", dest="filter",
                   help="Only list parameters whose names match the regular expression")

    p = verb["get"]
    _common(p)
    p.add_argument("parameter_names", nargs="+", metavar="parameter_name", help="Name of the parameter")
    p.add_argument("--hide-type", action="store_true", help="Hide the type information")

    p = verb["set"]
    _common(p)
    p.add_argument("params_and_values", nargs="+", metavar="name value",
                   help="Parameter name and value pair(s): name value [name value ...]")

    p = verb["describe"]
    _common(p)
    p.add_argument("parameter_names", nargs="+", help="Names of the parameters")

    p = verb["dump"]
    _common(p)
    p.add_argument("--output-dir", default=".", help="DEPRECATED: The absolute path where to save the generated file")
    p.add_argument("--print", action="store_true", help="DEPRECATED: Does nothing.")

    p = verb["load"]
    _common(p)
    p.add_argument("parameter_file", help="Parameter file")
    p.add_argument("--no-use-wildcard", action="store_true",
                   help="Do not load parameters in the '/**' namespace into the node")

    p = verb["delete"]
    _common(p)
    p.add_argument("parameter_name", help="Name of the parameter")
    return parser


def _connect(cli, args):
    """Wait for the node (Node not found otherwise) and give a ParamClient for it."""
    from hdd_tools.standins.ros2cli_lite.discovery import default_floor
    from hdd_tools.standins.ros2cli_lite.param_api import CliError, get_absolute_node_name, wait_for_node

    node_name = get_absolute_node_name(args.node_name)
    # The named node only: answered as soon as it shows up, not once the whole graph settled.
    spin_time = default_floor() if args.spin_time is None else args.spin_time
    if not wait_for_node(cli.node, node_name, args.include_hidden_nodes, spin_time + args.timeout):
        raise CliError("Node not found")
    return cli.param_client(node_name, args.service_timeout)


def _value_label(pvalue):
    """ros2param get's label and value for one rcl_interfaces/ParameterValue (None for an unknown type)."""
    from rcl_interfaces.msg import ParameterType as T

    table = {
        T.PARAMETER_BOOL: ("Boolean value is:", lambda v: v.bool_value),
        T.PARAMETER_INTEGER: ("Integer value is:", lambda v: v.integer_value),
        T.PARAMETER_DOUBLE: ("Double value is:", lambda v: v.double_value),
        T.PARAMETER_STRING: ("String value is:", lambda v: v.string_value),
        T.PARAMETER_BYTE_ARRAY: ("Byte values are:", lambda v: list(v.byte_array_value)),
        T.PARAMETER_BOOL_ARRAY: ("Boolean values are:", lambda v: list(v.bool_array_value)),
        T.PARAMETER_INTEGER_ARRAY: ("Integer values are:", lambda v: list(v.integer_array_value)),
        T.PARAMETER_DOUBLE_ARRAY: ("Double values are:", lambda v: list(v.double_array_value)),
        T.PARAMETER_STRING_ARRAY: ("String values are:", lambda v: list(v.string_array_value)),
        T.PARAMETER_NOT_SET: ("Parameter not set.", lambda v: None),
    }
    if pvalue.type not in table:
        return None
    label, get = table[pvalue.type]
    return label, get(pvalue)


def verb_get(cli, args) -> int:
    from hdd_tools.standins.ros2cli_lite.param_api import CliError

    client = _connect(cli, args)
    names = args.parameter_names
    multi = len(names) > 1
    response = client.get(names)
    # rclpy answers an empty list when any name is undeclared: ask one by one to say which.
    values = list(response.values) if len(response.values) == len(names) else [
        (lambda r: r.values[0] if r.values else None)(client.get([n])) for n in names]
    rc = 0
    for name, pvalue in zip(names, values):
        prefix = f"{name}: " if multi else ""
        if pvalue is None:
            if not multi:
                raise CliError("Parameter not set")
            print(f"{prefix}Parameter not set", file=sys.stderr)
            rc = 1
            continue
        labelled = _value_label(pvalue)
        if labelled is None:
            raise CliError(f"Unknown parameter type '{pvalue.type}'")
        label, value = labelled
        if args.hide_type:
            print(f"{prefix}{value}")
        else:
            print(f"{prefix}{label}" + ("" if value is None else f" {value}"))
    return rc


def _print_results(results, names, ok_text, fail_text, multi) -> None:
    for name, result in zip(names, results):
        msg = ok_text if result.successful else fail_text
        if result.reason:
            msg += ": " + result.reason
        print(f"{name}: {msg}" if multi else msg, file=sys.stdout if result.successful else sys.stderr)


def verb_set(cli, args) -> int:
    from rcl_interfaces.msg import Parameter
    from rclpy.parameter import get_parameter_value

    from hdd_tools.standins.ros2cli_lite.param_api import CliError

    items = args.params_and_values
    if len(items) % 2:
        raise CliError("Parameters must be provided as name/value pairs: name value [name value ...]. "
                       f"Got {len(items)} argument(s).")
    pairs = list(zip(items[::2], items[1::2]))
    client = _connect(cli, args)
    parameters = [Parameter(name=name, value=get_parameter_value(text)) for name, text in pairs]
    response = client.set(parameters)
    if len(response.results) != len(parameters):
        raise CliError(f"Unexpected response: {len(response.results)} results for {len(parameters)} parameters")
    _print_results(response.results, [n for n, _ in pairs], "Set parameter successful", "Setting parameter failed",
                   len(pairs) > 1)
    return 0


def verb_delete(cli, args) -> int:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

    client = _connect(cli, args)
    parameter = Parameter(name=args.parameter_name, value=ParameterValue(type=ParameterType.PARAMETER_NOT_SET))
    response = client.set([parameter])
    _print_results(response.results[:1], [args.parameter_name], "Deleted parameter successfully",
                   "Deleting parameter failed", False)
    return 0


def print_descriptor(descriptor) -> None:
    from hdd_tools.standins.ros2cli_lite.param_api import TYPE_STRINGS

    print("Parameter name:", descriptor.name)
    print("  Type:", TYPE_STRINGS.get(descriptor.type, descriptor.type))
    if descriptor.description:
        print("  Description:", descriptor.description)
    print("  Constraints:")
    if descriptor.read_only:
        print("    Read only: true")
    ranges = list(descriptor.floating_point_range) + list(descriptor.integer_range)
    if ranges:
        range_ = ranges[0]
        print("    Min value:", range_.from_value)
        print("    Max value:", range_.to_value)
        if range_.step:
            print("    Step:", range_.step)
    if descriptor.additional_constraints:
        print("    Additional constraints:", descriptor.additional_constraints)


def verb_describe(cli, args) -> int:
    client = _connect(cli, args)
    for descriptor in client.describe(args.parameter_names).descriptors:
        print_descriptor(descriptor)
    return 0


def verb_list(cli, args) -> int:
    from hdd_tools.standins.ros2cli_lite.param_api import TYPE_STRINGS, CliError, get_node_names

    try:
        regex = re.compile(args.filter) if args.filter is not None else None
    except re.error as exc:
        raise CliError(f"Invalid regular expression '{args.filter}': {exc}") from None
    if args.node_name:
        clients = [_connect(cli, args)]
    else:
        # Discovery settled (discovery.py; nothing to wait for in a warm daemon), then longer (up to --timeout)
        # while no node shows up.
        cli.wait_discovered(args.spin_time)
        start = time.monotonic()
        while True:
            services = {name for name, _ in cli.node.get_service_names_and_types()}
            nodes = [n for n in sorted(set(get_node_names(cli.node, args.include_hidden_nodes)))
                     if f"{n.full_name}/list_parameters" in services]
            if nodes or time.monotonic() - start >= args.timeout:
                break
            time.sleep(0.05)
        clients = [cli.param_client(n.full_name, args.service_timeout) for n in nodes]
    for client in clients:
        try:
            names = sorted(client.list(args.param_prefixes))
        except CliError as exc:
            print(exc, file=sys.stderr)
            continue
        if regex is not None:
            names = [name for name in names if regex.match(name)]
        if not args.node_name:
            print(f"{client.node_name}:")
        types = {}
        if args.param_type and names:
            types = {d.name: TYPE_STRINGS.get(d.type, d.type) for d in client.describe(names).descriptors}
        for name in names:
            print(f"  {name} (type: {types.get(name, 'not set')})" if args.param_type else f"  {name}")
    return 0


def _insert_dict(dictionary: dict, key: str, value) -> None:
    head, sep, rest = key.partition(PARAMETER_SEPARATOR_STRING)
    if sep:
        _insert_dict(dictionary.setdefault(head, {}), rest, value)
    else:
        dictionary[key] = value


def verb_dump(cli, args) -> int:
    import yaml  # here, not at the top: a daemon client imports this module only to parse its arguments
    from rclpy.parameter import parameter_value_to_python

    from hdd_tools.standins.ros2cli_lite.param_api import CliError

    if not os.path.isdir(args.output_dir):
        raise CliError(f"'{args.output_dir}' is not a valid directory.")
    client = _connect(cli, args)
    names = sorted(client.list())
    values = list(client.get(names).values) if names else []
    params: dict = {}
    for name, pvalue in zip(names, values):
        _insert_dict(params, name, parameter_value_to_python(pvalue))
    output = {client.node_name: {"ros__parameters": params}}
    if args.print:
        print("WARNING: '--print' is deprecated; this utility prints to stdout by default", file=sys.stderr)
    if args.output_dir == ".":
        print(yaml.dump(output, default_flow_style=False))
        return 0
    print("WARNING: '--output-dir' is deprecated; use redirection to save to a file", file=sys.stderr)
    path = os.path.join(args.output_dir, client.node_name[1:].replace("/", "__") + ".yaml")
    print("Saving to: ", path)
    with open(path, "w", encoding="utf-8") as f:
        yaml.dump(output, f, default_flow_style=False)
    return 0


def verb_load(cli, args) -> int:
    from hdd_common.params_file import ParamsFileError, load_params_file
    from rclpy.parameter import Parameter

    from hdd_tools.standins.ros2cli_lite.param_api import CliError

    # Read with PyYAML's own types. rclpy's parameter_dict_from_yaml_file re-parses str(value), which turns a
    # dumped 2.0e-06 into the string '2e-06' and makes a dump unloadable.
    try:
        sections = load_params_file(args.parameter_file)
    except ParamsFileError as exc:
        raise CliError(str(exc)) from None
    node = args.node_name if args.node_name.startswith("/") else "/" + args.node_name
    values: dict[str, object] = {}
    for section, params in sections.items():
        if (section == "/**" and not args.no_use_wildcard) or "/" + section.lstrip("/") == node:
            values.update(params)
    if not values:
        raise CliError(f"Param file does not contain parameters for {node}")
    try:
        parameters = [Parameter(name, value=value).to_parameter_msg() for name, value in values.items()]
    except (TypeError, ValueError) as exc:
        raise CliError(f"Invalid parameter file '{args.parameter_file}': {exc}") from None
    client = _connect(cli, args)
    response = client.set(parameters)
    if len(response.results) != len(parameters):
        raise CliError("Not all parameters set")
    for parameter, result in zip(parameters, response.results):
        _print_results([result], [parameter.name], f"Set parameter {parameter.name} successful",
                       f"Set parameter {parameter.name} failed", False)
    return 0


def absolute_paths(request: dict) -> None:
    """Paths relative to the caller's cwd, for the daemon (dump's '.' means stdout and stays)."""
    if request.get("parameter_file"):
        request["parameter_file"] = os.path.abspath(request["parameter_file"])
    if request.get("output_dir") not in (None, "."):
        request["output_dir"] = os.path.abspath(request["output_dir"])


def run(cli, args) -> int:
    """Run the parsed verb on a CLI node (direct or in the daemon); CliError for a user-facing failure."""
    return globals()[f"verb_{args._verb}"](cli, args)


def main(argv: list[str]) -> int:
    return verb_main(__name__, build_parser(), argv)
