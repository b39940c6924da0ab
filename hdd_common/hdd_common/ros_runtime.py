"""Start-up and spin of the project's nodes (imports rclpy): one clear line and an exit code, never a traceback.

Executor: rclpy's EventsExecutor where it exists (measured here: ~4.3k lock-step round trips/s between two
processes against ~3k for the SingleThreadedExecutor, at half the CPU); the MultiThreadedExecutor is unusable
for lock-step (< 20/s).
"""
from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Protocol

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


class RunnableNode(Protocol):
    """A node that knows when it is done and with which exit code."""

    done: rclpy.task.Future  # result: exit code


class StartupError(Exception):
    """A user error found while the node starts (bad parameter, mismatch): printed as one line, exit 2."""


def make_executor(kind: str = "events"):  # noqa: ANN201 - rclpy has no common executor base with spin_until
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor()
        except ImportError:
            pass
    return SingleThreadedExecutor()


def run_node(name: str, factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """rclpy.init, build the node, spin until its `done` future completes or SIGINT/SIGTERM; return exit code."""
    argv = sys.argv if args is None else args
    problem = _params_file_problem(argv)
    if problem:  # checked before rcl, which would log a multi-line parser error of its own
        print(f"{name}: {problem}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=argv)
    except Exception as exc:  # bad --ros-args (malformed params file, unknown flag) are refused by rcl here
        print(f"{name}: invalid ROS arguments: {_first_line(exc)}", file=sys.stderr)
        return 2
    node = None
    executor = None
    code = 0
    try:
        node = factory()
        executor = make_executor(getattr(node, "executor_kind", "events"))
        executor.add_node(node)
        # Always with a timeout: rclpy 7.1's EventsExecutor never fires timers when spun without one.
        while rclpy.ok() and not node.done.done():  # SIGINT/SIGTERM shut the context down
            try:
                executor.spin_until_future_complete(node.done, timeout_sec=1.0)
            except RCLError:
                if rclpy.ok():
                    raise
                break  # the signal arrived while the executor was building its wait set
        code = int(node.done.result()) if node.done.done() else 0
    except StartupError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0 if node is None else int(getattr(node, "interrupted_exit_code", 0))
    finally:
        if executor is not None:
            # Stop the executor (the EventsExecutor's own thread runs the timers) before the node goes away rather
            # than at interpreter exit: the suspected cause of an occasional SIGABRT after SIGINT (2 of 3 full runs).
            try:
                executor.remove_node(node)
                executor.shutdown(timeout_sec=1.0)
            except Exception:  # noqa: BLE001 - a context already shut down: nothing left to stop
                pass
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
    return code


def _params_file_problem(argv: list[str]) -> str | None:
    """Why a `--params-file` given in the ROS arguments cannot be used, or None."""
    from hdd_common.params_file import (GRAPH_NODES, ParamsFileError, load_params_file, unknown_section_reason,
                                        unknown_sections)

    for i, arg in enumerate(argv[:-1]):
        if arg == "--params-file":
            try:
                sections = load_params_file(argv[i + 1])
            except ParamsFileError as exc:
                return str(exc)
            # rcl ignores a section no node matches; the bringup refuses it, and so does each node (a typo).
            for section in unknown_sections(sections, GRAPH_NODES):
                return unknown_section_reason(argv[i + 1], section, GRAPH_NODES)
    return None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
