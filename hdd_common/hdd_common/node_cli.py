"""Command line of the node executables, before any ROS start-up: `--help` and refusal of unused arguments.

No rclpy import: `--help` must answer without initialising ROS. The help text is generated from the ParamSpec
tables (each package's parameters.py), so it cannot drift from what the node declares.

Arguments a node understands live inside `--ros-args ... [--]` scopes; anything outside them is not used by our
nodes. rcl would silently read `name:=value` outside a scope as a deprecated remap rule (the README once said
`controller -p controller_type:=pd`, which ran RISE-NN): such arguments are refused with exit code 2.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import sys
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field

from hdd_common.param_spec import ParamSpec

HELP_FLAGS = ("-h", "--help")
WIDTH = 100  # columns of the help text
EXIT_USAGE = 2  # bad command line, refused parameter, or a mismatch found at start-up


@dataclass(frozen=True)
class TopicUse:
    """A topic a node publishes ("pub") or subscribes to ("sub")."""

    direction: str
    name: str
    type_name: str
    purpose: str


@dataclass(frozen=True)
class NodeUsage:
    """What `--help` prints for one executable."""

    program: str  # e.g. "ros2 run hdd_plant_pkg plant"
    node_name: str
    summary: str
    parameter_groups: Sequence[tuple[str, Sequence[ParamSpec]]]
    topics: Sequence[TopicUse]
    exit_codes: Sequence[tuple[int, str]]
    examples: Sequence[str] = field(default_factory=tuple)
    notes: Sequence[str] = field(default_factory=tuple)


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(the tool's own arguments, the `--ros-args ...` part for rclpy.init), split at the first `--ros-args`."""
    argv = list(argv)
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []


def user_arguments(argv: Sequence[str]) -> list[str]:
    """The arguments of argv[1:] that lie outside every `--ros-args ... [--]` scope (rcl's own rule)."""
    outside: list[str] = []
    in_ros_scope = False
    for arg in argv[1:]:
        if arg == "--ros-args":
            in_ros_scope = True
        elif in_ros_scope and arg == "--":
            in_ros_scope = False
        elif not in_ros_scope:
            outside.append(arg)
    return outside


def unused_arguments_message(program: str, unused: Sequence[str]) -> str:
    """One line: what was not used and how to pass it as a ROS argument."""
    shown = " ".join(unused)
    hint = ""
    overrides = [a for a in unused if ":=" in a]
    if overrides:
        hint = f"; parameters go after --ros-args, e.g. {program} --ros-args -p {overrides[0]}"
    return f"{program}: unused argument(s) '{shown}' (this node takes only --help and ROS arguments){hint}"


def handle_command_line(usage: NodeUsage, argv: Sequence[str] | None = None) -> int | None:
    """Print help (exit 0) or refuse unused arguments (exit 2); None when the node should start."""
    argv = list(sys.argv if argv is None else argv)
    outside = user_arguments(argv)
    if any(arg in HELP_FLAGS for arg in outside):
        try:
            print(help_text(usage), flush=True)
        except BrokenPipeError:  # `--help | head`: the reader left; nothing more to say
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    if outside:
        print(unused_arguments_message(usage.program, outside), file=sys.stderr)
        return EXIT_USAGE
    return None


def _type_label(spec: ParamSpec) -> str:
    return {bool: "bool", int: "int", float: "double", str: "string"}[type(spec.default)]


def _default_text(spec: ParamSpec) -> str:
    if isinstance(spec.default, bool):
        return "true" if spec.default else "false"
    if isinstance(spec.default, float):
        return f"{spec.default:g}"
    return str(spec.default)


def parameter_lines(specs: Sequence[ParamSpec]) -> list[str]:
    """One aligned line per parameter: name, type, default with unit, allowed range; its description below."""
    rows = []
    for spec in specs:
        unit = f" {spec.unit}" if spec.unit else ""
        allowed = "" if isinstance(spec.default, bool) else spec.range_text()
        flags = " (read-only at run time)" if spec.read_only else ""
        rows.append((spec.name, _type_label(spec), _default_text(spec) + unit, allowed, spec.description + flags))
    widths = [max(len(row[i]) for row in rows) for i in range(4)] if rows else [0] * 4
    lines = []
    for name, kind, default, allowed, description in rows:
        head = (f"  {name:<{widths[0]}}  {kind:<{widths[1]}}  default {default:<{widths[2]}}  "
                f"{allowed}").rstrip()
        lines.append(head)
        lines += textwrap.wrap(description, WIDTH, initial_indent="      ", subsequent_indent="      ")
    return lines


def help_text(usage: NodeUsage) -> str:
    """The full `--help` text of a node executable."""
    lines = [f"usage: {usage.program} [-h] [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] ...]", "",
             *textwrap.wrap(usage.summary, WIDTH), "",
             f"Node /{usage.node_name}. Every parameter is a ROS parameter (units SI): set it at start with",
             f"  {usage.program} --ros-args -p NAME:=VALUE   or   --params-file FILE.yaml",
             f"or while running with `ros2 param set /{usage.node_name} NAME VALUE` (validated; refused with a",
             "reason, the loop unharmed)."]
    for title, specs in usage.parameter_groups:
        lines += ["", f"{title}:", *parameter_lines(specs)]
    if usage.topics:
        lines += ["", "topics:"]
        width = max(len(t.name) for t in usage.topics)
        type_width = max(len(t.type_name) for t in usage.topics)
        for t in usage.topics:
            lines.append(f"  {t.direction:<3}  {t.name:<{width}}  {t.type_name:<{type_width}}  {t.purpose}")
    lines += ["", "exit codes:", *(f"  {code}  {meaning}" for code, meaning in usage.exit_codes)]
    if usage.notes:
        lines += ["", *usage.notes]
    if usage.examples:
        lines += ["", "examples:", *(f"  {example}" for example in usage.examples)]
    return "\n".join(lines)


def dump_stacks_on_sigusr1() -> None:
    """``kill -USR1 <pid>`` prints every thread's stack to stderr (faulthandler: no GIL needed), for a process
    that hangs: the nodes and the ros2 fallback install it at start-up."""
    if hasattr(signal, "SIGUSR1"):
        faulthandler.register(signal.SIGUSR1, all_threads=True)
