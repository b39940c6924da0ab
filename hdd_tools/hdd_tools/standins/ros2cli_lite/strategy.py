"""How a graph verb (param, topic, node, action) runs, after ros2cli.node.strategy.NodeStrategy: through the daemon;
when none is running, one is started and this call waits for it (ros2cli runs that call direct instead; here both
wait for discovery to settle, and the daemon keeps what it found for the next calls). A direct (short-lived) CLI node
when no daemon comes up. `--no-daemon` runs direct and spawns nothing.

A verb module provides `build_parser()`, `run(cli, args) -> int` (raising CliError for user-facing failures) and
optionally absolute_paths(request_dict) (makes path arguments absolute before the daemon, which has its own cwd,
sees them) and DIRECT_VERBS (verbs that stream for a long time, e.g. `topic echo`: always direct).
"""
from __future__ import annotations

import argparse
import importlib
import signal
import sys


def verb_parsers(command: str, verbs: dict[str, str]) -> tuple[argparse.ArgumentParser,
                                                                   dict[str, argparse.ArgumentParser]]:
    """`ros2 <command>`'s parser laid out as ros2cli's, and one sub-parser per verb (verb -> its one-line help)."""
    parser = argparse.ArgumentParser(prog=f"ros2 {command}", description=f"Various {command} related sub-commands",
                                     epilog=f"Call `ros2 {command} <command> -h` for more detailed usage.")
    sub = parser.add_subparsers(title="Commands", dest="_verb", metavar="")
    return parser, {name: sub.add_parser(name, help=text, description=text) for name, text in verbs.items()}


def add_strategy_arguments(parser: argparse.ArgumentParser) -> None:
    """ros2cli.node.strategy.add_arguments."""
    parser.add_argument("--spin-time", type=float, default=None,
                        help="Spin time in seconds to wait for discovery (only applies when not using an already "
                             "running daemon); default: until discovery settles (discovery.py: at least one "
                             "participant announcement period, 3.5 s, at most 10 s)")
    parser.add_argument("-s", "--use-sim-time", action="store_true", default=False,
                        help="Enable ROS simulation time (accepted for compatibility; unused)")
    parser.add_argument("--no-daemon", action="store_true", help="Do not spawn nor use an already running daemon")


def run_direct(module_name: str, args: argparse.Namespace) -> int:
    """Run the verb on a fresh CLI node in this process; exit codes as ros2cli (1 on CliError, 2 on Ctrl-C)."""
    from hdd_tools.standins.ros2cli_lite.param_api import CliError, CliNode

    from hdd_common.ros.ros_runtime import CleanupWatchdog

    module = importlib.import_module(module_name)
    watchdog = None
    try:
        with CliNode() as cli:
            try:
                code = int(module.run(cli, args) or 0)
            except KeyboardInterrupt:
                code = int(signal.SIGINT)
            # Leaving the block destroys the CLI node, which can hang on a busy machine (seen: `topic hz` alive 30 s
            # after its SIGINT, in rclpy's destroy_node): bounded, the stacks printed if it runs over.
            watchdog = CleanupWatchdog("ros2", lambda: code)
        return code
    except CliError as exc:
        print(exc, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return int(signal.SIGINT)
    finally:
        if watchdog is not None:
            watchdog.cancel()


def verb_main(module_name: str, parser: argparse.ArgumentParser, argv: list[str]) -> int:
    """The entry of a graph verb module (node, param, topic): parse, print the help without a verb, else run it."""
    args = parser.parse_args(argv)
    if not args._verb:
        parser.print_help()
        return 0
    return run_verb(module_name, argv, args)


def run_verb(module_name: str, argv: list[str], args: argparse.Namespace) -> int:
    """Through the daemon (started if need be), direct with --no-daemon or for a DIRECT_VERBS verb."""
    module = importlib.import_module(module_name)
    direct = getattr(args, "no_daemon", False) or getattr(args, "_verb", None) in getattr(module, "DIRECT_VERBS", ())
    if not direct:
        from hdd_tools.standins.ros2cli_lite import daemon

        request = dict(vars(args))
        if hasattr(module, "absolute_paths"):
            module.absolute_paths(request)
        try:
            reply = daemon.request(module_name, request)
            if reply is None:
                # ros2cli runs this call direct and spawns the daemon for the next; that call then asks a daemon
                # whose discovery has only begun. Both wait for discovery to settle, so wait for the daemon.
                reply = daemon.start_and_request(module_name, request)
        except KeyboardInterrupt:
            return int(signal.SIGINT)
        if reply is not None:
            sys.stdout.write(reply["out"])
            sys.stdout.flush()
            sys.stderr.write(reply["err"])
            return int(reply["rc"])
    return run_direct(module_name, args)
