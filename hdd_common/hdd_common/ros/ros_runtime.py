"""Start-up and spin of the project's nodes (imports rclpy): one clear line and an exit code, never a traceback.

Signals: SIGINT and SIGTERM are blocked in every thread before rclpy starts (the middleware's threads inherit the
mask) and taken by one thread with sigwait, which asks the spin loop to stop. rclpy's own handlers are not
installed: they raise KeyboardInterrupt wherever the main thread happens to be (inside destroy_node, in a
`finally`), which printed tracebacks when a second signal came (`ros2 run` forwards SIGINT, so a Ctrl-C arrives
twice). Any number of signals now gives one clean stop.

Executor: rclpy's EventsExecutor where it exists (more lock-step round trips per second between two processes
than the SingleThreadedExecutor, at less CPU); the MultiThreadedExecutor is far too slow for lock-step.
"""
from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from hdd_common.node_cli import (EXIT_USAGE, NodeUsage, dump_stacks_on_sigusr1, handle_command_line,
                                  unused_arguments_message, user_arguments)

STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})
SPIN_SLICE = 0.2  # s: the spin loop looks at the stop request at least this often (a wake() makes it sooner)
DRAIN_QUIET = 0.25  # s: after a stop signal, a draining node stops once it made no progress for this long
DRAIN_LIMIT = 5.0  # s: ... and at the latest after this long (a publisher that never stops)
CLEANUP_LIMIT = 10.0  # s: a process whose exit code is decided ends within this long of the end of its spin
CLEANUP_BACKSTOP = 15.0  # s: ... or, if even the watchdog cannot run, with code 1 within this long


class RunnableNode(Protocol):
    """A node that knows when it is done and with which exit code."""

    done: rclpy.task.Future  # result: exit code


class StartupError(Exception):
    """A user error found while the node starts (bad parameter, mismatch): printed as one line, exit 2."""


def make_executor(kind: str = "events"):  # rclpy has no common executor base with spin_until
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor()
        except ImportError:
            pass
    return SingleThreadedExecutor()


class StopSignals:
    """SIGINT/SIGTERM for the life of the process: blocked in every thread created from now on and taken by one
    daemon thread; each sets `requested` and calls `wake` (the executor's). A signal delivered to a thread that
    already existed goes to the Python-level handler, which does the same: never a KeyboardInterrupt."""

    def __init__(self) -> None:
        self.requested = threading.Event()
        self.received = 0
        self.wake: Callable[[], None] | None = None
        for signum in STOP_SIGNALS:
            signal.signal(signum, self._on_python_signal)
        signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        threading.Thread(target=self._take_signals, name="stop-signals", daemon=True).start()

    def ignore_further(self) -> None:
        """From now on ignore SIGINT/SIGTERM (main thread only): at interpreter exit Python puts its handlers back
        to the default, and a late signal delivered to a thread that does not block it (one created before this
        object, e.g. by an import) would then kill the process (exit -2, seen with 5 signals in a row)."""
        previous_hook = sys.unraisablehook

        def drop_raced_signal(unraisable: Any) -> None:
            # A stop signal taken by the C handler just before SIG_IGN, whose Python handler is then gone: CPython
            # reports it as "OSError: Signal 2 ignored due to race condition" on stderr (seen with 5 SIGINTs). We
            # are stopping anyway.
            exc = unraisable.exc_value
            if isinstance(exc, OSError) and "ignored due to race condition" in str(exc):
                return
            previous_hook(unraisable)

        sys.unraisablehook = drop_raced_signal
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)

    def _take_signals(self) -> None:
        while True:
            signal.sigwait(STOP_SIGNALS)
            self._request()

    def _on_python_signal(self, _signum: int, _frame: object) -> None:
        self._request()

    def _request(self) -> None:
        self.received += 1
        self.requested.set()
        wake = self.wake
        if wake is not None:
            try:
                wake()
            except Exception:  # noqa: BLE001 - an executor already shut down needs no wake-up
                pass


def run_node(name: str, factory: Callable[[], Node], args: list[str] | None = None,
             usage: NodeUsage | None = None, drain_progress: Callable[[Node], int] | None = None,
             exit_process: bool = False) -> int:
    """rclpy.init, build the node, spin until its `done` future completes or SIGINT/SIGTERM; return exit code.

    usage: answer `--help` from it (without starting ROS). Arguments outside `--ros-args` are refused (exit 2).
    drain_progress: a counter of work done (the recorder: messages written); after a stop signal the node keeps
    spinning while it grows, so that what already arrived is not lost.
    exit_process: end the process here, once ROS is cleaned up, instead of returning (see `end_process`).
    """
    argv = list(sys.argv if args is None else args)
    dump_stacks_on_sigusr1()
    if usage is not None:
        answered = handle_command_line(usage, argv)
        if answered is not None:
            return answered
    elif user_arguments(argv):
        print(unused_arguments_message(name, user_arguments(argv)), file=sys.stderr)
        return EXIT_USAGE
    problem = _params_file_problem(argv)
    if problem:  # checked before rcl, which would log a multi-line parser error of its own
        print(f"{name}: {problem}", file=sys.stderr)
        return 2
    stop = StopSignals()  # before rclpy.init: the middleware's threads must inherit the blocked mask
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - bad --ros-args (malformed params file, unknown flag) are refused by rcl here
        print(f"{name}: invalid ROS arguments: {_first_line(exc)}", file=sys.stderr)
        stop.ignore_further()
        return 2
    node = None
    executor = None
    code = 0
    try:
        node = factory()
        executor = make_executor(getattr(node, "executor_kind", "events"))
        executor.add_node(node)
        stop.wake = executor.wake
        _spin(executor, node, stop.requested.is_set)
        if not node.done.done() and drain_progress is not None:
            _drain(executor, node, drain_progress)
        code = int(node.done.result()) if node.done.done() else int(getattr(node, "interrupted_exit_code", 0))
    except StartupError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0 if node is None else int(getattr(node, "interrupted_exit_code", 0))
    except BaseException:
        code = 1  # a bug: the traceback is printed on the way out, and a hung clean-up still ends with 1
        raise
    finally:
        stop.wake = None
        watchdog = CleanupWatchdog(name, lambda: code) if exit_process else None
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
                closed = close()  # a node may report a failure found while closing (the recorder: a full disk)
                if isinstance(closed, int) and closed and not code:
                    code = closed
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
        stop.ignore_further()
    # Everything ROS owned is gone (destroy_node removed the participant and its shared-memory files): spare the
    # interpreter the full garbage collection it runs at exit, 1.5-2.4 s of CPU measured for the plant.
    gc.freeze()
    if watchdog is not None:
        watchdog.cancel()
        end_process(code)
    return code


class CleanupWatchdog:
    """Ends the process with its decided exit code when the clean-up after the spin hangs.

    Seen once in CI with both cores busy: a controller that had refused a sample_time mismatch printed its last
    line, then did not exit for over 9 s. Where it hung is printed (every thread's stack) before the exit.
    """

    def __init__(self, name: str, code: Callable[[], int]) -> None:
        self._timer = threading.Timer(CLEANUP_LIMIT, self._expire, args=(name, code))
        self._timer.daemon = True
        self._timer.start()
        # The timer above needs the GIL; a clean-up stuck in C++ while holding it would stop it too. faulthandler's
        # own thread needs no GIL: it prints the stacks and exits with code 1 once CLEANUP_BACKSTOP has passed.
        faulthandler.dump_traceback_later(CLEANUP_BACKSTOP, exit=True)

    def cancel(self) -> None:
        self._timer.cancel()
        faulthandler.cancel_dump_traceback_later()

    @staticmethod
    def _expire(name: str, code: Callable[[], int]) -> None:
        print(f"[{name}] clean-up did not finish within {CLEANUP_LIMIT:g} s; exiting with code {code()}; "
              "stacks:", file=sys.stderr, flush=True)
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        end_process(code())


def end_process(code: int) -> None:
    """Exit now, without the interpreter's finalisation: every ROS entity is already destroyed, and the
    middleware's C++ static destructors that run at a normal exit join threads of their own, which a Python
    watchdog can no longer interrupt."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can reach the reader
            pass
    os._exit(code)


def _spin(executor, node: Node, stopped: Callable[[], bool], timeout: float | None = None) -> None:
    """Spin until the node is done, a stop is requested, the context is shut down, or `timeout` passes."""
    end = None if timeout is None else time.monotonic() + timeout
    # Always with a timeout: rclpy 7.1's EventsExecutor never fires timers when spun without one.
    while rclpy.ok() and not node.done.done() and not stopped():
        slice_ = SPIN_SLICE if end is None else min(SPIN_SLICE, end - time.monotonic())
        if slice_ <= 0:
            return
        try:
            executor.spin_until_future_complete(node.done, timeout_sec=slice_)
        except RCLError:
            if rclpy.ok():
                raise
            return  # the context was shut down while the executor was building its wait set


def _drain(executor, node: Node, progress: Callable[[Node], int]) -> None:
    """Keep spinning while `progress(node)` grows (bounded by DRAIN_LIMIT)."""
    end = time.monotonic() + DRAIN_LIMIT
    last = progress(node)
    while time.monotonic() < end and not node.done.done():
        _spin(executor, node, lambda: False, timeout=min(DRAIN_QUIET, end - time.monotonic()))
        now = progress(node)
        if now == last:
            return
        last = now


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
