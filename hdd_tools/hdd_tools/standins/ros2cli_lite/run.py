"""`ros2 run <package> <executable> [argv ...]`, after ros2run: ament index lookup of `lib/<package>/<executable>`."""
from __future__ import annotations

import argparse
import os
import shlex
import signal
import subprocess
import sys

from ament_index_python.packages import PackageNotFoundError, get_package_prefix


def get_executable_paths(package_name: str) -> list[str]:
    """Executables under `<prefix>/lib/<package>`, as ros2pkg lists them."""
    base = os.path.join(get_package_prefix(package_name), "lib", package_name)
    paths = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = [d for d in dirnames if not d.startswith(".")]  # skip hidden dirs like ros2pkg does
        for name in filenames:
            path = os.path.join(dirpath, name)
            if os.access(path, os.X_OK):
                paths.append(path)
    return sorted(paths)


def get_executable_path(package_name: str, executable_name: str) -> str | list[str] | None:
    matches = [p for p in get_executable_paths(package_name) if os.path.basename(p) == executable_name]
    if not matches:
        return None
    return matches[0] if len(matches) == 1 else matches


def run_executable(path: str, argv: list[str], prefix: list[str] | None = None) -> int:
    cmd = [*(prefix or []), path, *argv]
    # Python scripts run with this interpreter, as a shebang would; forward SIGINT/SIGTERM to the child.
    process = subprocess.Popen(cmd)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: process.send_signal(signum))
    while True:
        try:
            code = process.wait()
            break
        except KeyboardInterrupt:
            continue
    # The child is gone: ignore the rest of a burst of signals. At exit Python puts SIG_DFL back for any signal it
    # has a handler for, and a late SIGINT then killed this wrapper (exit -2 with 5 SIGINTs, both cores busy);
    # SIG_IGN is left alone.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    return code


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="ros2 run", description="Run a package specific executable")
    parser.add_argument(
        "--prefix",
        help="Prefix command, which should go before the executable. Command must be wrapped in quotes if it "
        "contains spaces (e.g. --prefix 'gdb -ex run --args').",
    )
    parser.add_argument("package_name", help="Name of the ROS package")
    parser.add_argument("executable_name", help="Name of the executable")
    parser.add_argument("argv", nargs=argparse.REMAINDER, help="Pass arbitrary arguments to the executable")
    args = parser.parse_args(argv)
    try:
        path = get_executable_path(args.package_name, args.executable_name)
    except PackageNotFoundError:
        print(f"Package '{args.package_name}' not found", file=sys.stderr)
        return 1
    if isinstance(path, list):
        print("Multiple executables found:" + "".join(f"\n- {p}" for p in path), file=sys.stderr)
        return 1
    if path is None:
        print("No executable found", file=sys.stderr)
        return 1
    prefix = shlex.split(args.prefix) if args.prefix is not None else None
    return run_executable(path, args.argv, prefix)
