"""The ros2cli_lite daemon, after ros2cli's `ros2 daemon`: one long-lived hidden node that keeps the discovered graph,
so that `ros2 param|topic|node|action` calls skip rclpy's import, init and discovery (the real daemon serves XML-RPC
on a port per domain; this one a Unix socket per domain and environment).

- The first graph verb that finds no daemon spawns one (`python -m ...daemon serve`, own session, no stdio) and
  waits for it; later calls send their parsed arguments as JSON and get (exit code, stdout, stderr) back.
- A daemon listens only once its discovery settled (discovery.py: at least one participant announcement period):
  asked earlier it would answer from a half-discovered graph (ros2cli's daemon does, e.g. a lone controller's topics
  missing from the second and third `ros2 topic list`). A call that finds a daemon starting waits for it too.
- One socket per ROS_DOMAIN_ID, discovery settings, RMW and code location (two checkouts never share a daemon):
  /tmp/hdd-ros2cli-lite-<uid>/<key>.sock, with a flock'ed <key>.lock so only one daemon serves a key.
- Requests run concurrently, one thread each, on the same node (its executor spins in its own thread); each
  request's print() output is captured per thread.
- It exits (none is left behind per domain ever used): after HDD_ROS2_DAEMON_IDLE seconds without a request
  (default 600; ros2cli's waits 2 h); once its domain has held no node but ros2cli's own for
  HDD_ROS2_DAEMON_EMPTY seconds (default 30: the run it served is over); on `ros2 daemon stop`; and, when its domain
  was locked by a run or test when it started (hdd_tools.rostools.ros_domain), as soon as that lock is released.

`ros2 daemon start|stop|status` print what ros2cli prints. This module imports no rclpy unless it serves.
"""
from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
import importlib
import io
import json
import os
import socket
import sys
import threading
import time

PROTOCOL = 1
DEFAULT_IDLE_S = 600.0
DEFAULT_EMPTY_S = 30.0
READY_TIMEOUT_S = 30.0  # a spawned daemon: rclpy's start-up on a busy machine plus discovery.LIMIT_S
CLI_NODE_PREFIX = "_ros2cli"  # this daemon's node and the direct calls' nodes (param_api.CliNode)
_ENV_KEYS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY",
             "RMW_IMPLEMENTATION", "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def _paths() -> tuple[str, str, str]:
    """(socket, lock file, log file) for this environment."""
    folder = f"/tmp/hdd-ros2cli-lite-{os.getuid()}"
    os.makedirs(folder, mode=0o700, exist_ok=True)
    env = "|".join(os.environ.get(k, "") for k in _ENV_KEYS)
    where = os.path.dirname(os.path.abspath(__file__))
    digest = hashlib.sha1(f"{PROTOCOL}|{env}|{where}|{sys.executable}".encode()).hexdigest()[:12]
    stem = os.path.join(folder, f"domain{os.environ.get('ROS_DOMAIN_ID', '0')}-{digest}")
    return stem + ".sock", stem + ".lock", stem + ".log"


def _exchange(message: dict, timeout: float | None = None) -> dict | None:
    """Send one request, return the reply; None when no daemon listens."""
    path = _paths()[0]
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.settimeout(2.0)
        try:
            sock.connect(path)
        except (FileNotFoundError, ConnectionRefusedError, socket.timeout):
            return None
        sock.settimeout(timeout)
        sock.sendall(json.dumps(message).encode())
        sock.shutdown(socket.SHUT_WR)
        data = b"".join(iter(lambda: sock.recv(65536), b""))
    except (BrokenPipeError, ConnectionResetError):
        return None
    finally:
        sock.close()
    if not data:
        return None  # the daemon died or stopped while answering: the caller runs direct
    return json.loads(data)


def request(module_name: str, args: dict) -> dict | None:
    """Run a verb in the daemon: {"rc", "out", "err"}, or None when no daemon is running."""
    return _exchange({"op": "run", "protocol": PROTOCOL, "module": module_name, "args": args})


def is_running() -> bool:
    reply = _exchange({"op": "ping", "protocol": PROTOCOL}, timeout=5.0)
    return bool(reply and reply.get("ok"))


def spawn():
    """Start a daemon in the background (its own session, no stdio); returns at once."""
    import subprocess

    log = _paths()[2]
    with open(log, "ab") as out:
        return subprocess.Popen([sys.executable, "-m", "hdd_tools.standins.ros2cli_lite.daemon", "serve"],
                                stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True, close_fds=True)


def _is_locked(path: str) -> bool:
    """Does some process hold an flock on ``path``? (False when the file does not exist.)"""
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    except OSError:
        return True
    finally:
        os.close(fd)


def _key_is_locked() -> bool:
    """Does a daemon (serving or still starting) hold this key's lock?"""
    return _is_locked(_paths()[1])


def start_and_request(module_name: str, args: dict, timeout: float = READY_TIMEOUT_S) -> dict | None:
    """No daemon answered: start one unless one is starting, wait until it listens (its discovery settled) and run
    the verb there. None when no daemon came up within `timeout` (the caller runs direct; see the daemon's log)."""
    proc = None if _key_is_locked() else spawn()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        reply = request(module_name, args)
        if reply is not None:
            return reply
        if not _key_is_locked() and (proc is None or proc.poll() is not None):
            if proc is not None:
                return None  # ours ended without serving
            proc = spawn()  # the one that was starting has gone
        time.sleep(0.05)
    return None


class _PerThreadStream(io.TextIOBase):
    """sys.stdout/sys.stderr of the daemon: each request thread's print() goes to that request's buffer."""

    def __init__(self, fallback) -> None:  # a text stream
        self.local = threading.local()
        self.fallback = fallback

    def write(self, text: str) -> int:
        buffer = getattr(self.local, "buffer", None)
        (buffer if buffer is not None else self.fallback).write(text)
        return len(text)

    def flush(self) -> None:
        if getattr(self.local, "buffer", None) is None:
            self.fallback.flush()

    @contextlib.contextmanager
    def capture(self):
        self.local.buffer = io.StringIO()
        try:
            yield self.local.buffer
        finally:
            self.local.buffer = None


def _domain_lock_is_free() -> bool:
    """Is the ros_domain lock of our ROS_DOMAIN_ID free (no run or test holds the domain)?"""
    return not _is_locked(f"/tmp/hdd-ros-domain-{os.environ.get('ROS_DOMAIN_ID', '0')}.lock")


class Server:
    def __init__(self, cli, idle_timeout: float, empty_timeout: float = DEFAULT_EMPTY_S) -> None:
        self.cli = cli  # a param_api.CliNode
        self.domain_was_locked = not _domain_lock_is_free()
        self.idle_timeout = idle_timeout
        self.empty_timeout = empty_timeout
        self.empty_since: float | None = None  # since when the domain holds no node but ros2cli's
        self.active = 0
        self.last = time.monotonic()
        self.lock = threading.Lock()
        self.stopping = threading.Event()
        self.out = _PerThreadStream(sys.stdout)
        self.err = _PerThreadStream(sys.stderr)

    def run_verb(self, message: dict) -> dict:
        from hdd_tools.standins.ros2cli_lite.param_api import CliError

        with self.out.capture() as out, self.err.capture() as err:
            try:
                module = importlib.import_module(message["module"])
                rc = int(module.run(self.cli, argparse.Namespace(**message["args"])) or 0)
            except CliError as exc:
                print(exc, file=sys.stderr)
                rc = 1
            except Exception as exc:  # noqa: BLE001 - one line to the user, the traceback to the daemon's log
                import traceback

                print(f"ros2 daemon: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
                self.err.fallback.write(traceback.format_exc())
                rc = 1
            return {"rc": rc, "out": out.getvalue(), "err": err.getvalue()}

    def handle(self, conn: socket.socket) -> None:
        try:
            data = b"".join(iter(lambda: conn.recv(65536), b""))
            message = json.loads(data)
            if message.get("protocol") != PROTOCOL:
                reply = {"rc": 1, "out": "", "err": "ros2 daemon: protocol mismatch; run `ros2 daemon stop`\n"}
            elif message.get("op") == "ping":
                reply = {"ok": True, "pid": os.getpid()}
            elif message.get("op") == "stop":
                reply = {"ok": True}
                self.stopping.set()
            else:
                reply = self.run_verb(message)
            conn.sendall(json.dumps(reply).encode())
        except (OSError, ValueError, KeyError) as exc:
            self.err.fallback.write(f"request failed: {exc}\n")
        finally:
            conn.close()
            with self.lock:
                self.active -= 1
                self.last = time.monotonic()

    def _empty_for(self) -> float:
        """Seconds for which the domain has held no node but ros2cli's (this daemon's, direct calls')."""
        names = self.cli.node.get_node_names_and_namespaces()
        if any(not name.startswith(CLI_NODE_PREFIX) for name, _ in names):
            self.empty_since = None
            return 0.0
        now = time.monotonic()
        self.empty_since = now if self.empty_since is None else self.empty_since
        return now - self.empty_since

    def serve(self, listener: socket.socket) -> None:
        listener.settimeout(0.5)
        while not self.stopping.is_set():
            try:
                conn, _ = listener.accept()
            except socket.timeout:
                with self.lock:
                    idle = self.active == 0
                    if idle and time.monotonic() - self.last > self.idle_timeout:
                        return
                if idle and self.domain_was_locked and _domain_lock_is_free():
                    return  # the run or test that held our domain has ended
                if idle and self._empty_for() > self.empty_timeout:
                    return  # the run it served is over; the next call starts a daemon again
                continue
            with self.lock:
                self.active += 1
            conn.settimeout(None)
            threading.Thread(target=self.handle, args=(conn,), daemon=True).start()


def serve(idle_timeout: float, empty_timeout: float = DEFAULT_EMPTY_S) -> int:
    path, lock_path, _ = _paths()
    lock_fd = os.open(lock_path, os.O_CREAT | os.O_RDWR, 0o600)
    try:
        fcntl.flock(lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return 0  # another daemon serves this key
    from hdd_tools.standins.ros2cli_lite.param_api import CliNode

    with CliNode(f"{CLI_NODE_PREFIX}_daemon") as cli:
        cli.wait_discovered()  # listen only once the graph is complete (callers wait for the socket)
        server = Server(cli, idle_timeout, empty_timeout)
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)
        listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        listener.bind(path)
        listener.listen(64)
        sys.stdout, sys.stderr = server.out, server.err
        print(f"ros2cli_lite daemon {os.getpid()} serving {path}", file=sys.stderr)
        try:
            server.serve(listener)
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)
            listener.close()
            sys.stdout, sys.stderr = server.out.fallback, server.err.fallback
    os.close(lock_fd)
    return 0


def main(argv: list[str]) -> int:
    """`ros2 daemon start|stop|status` (ros2cli's messages)."""
    parser = argparse.ArgumentParser(prog="ros2 daemon", description="Various daemon related sub-commands")
    sub = parser.add_subparsers(title="Commands", dest="_verb", metavar="")
    sub.add_parser("start", help="Start the daemon if it isn't running")
    sub.add_parser("status", help="Output the status of the daemon")
    sub.add_parser("stop", help="Stop the daemon if it is running")
    serve_parser = sub.add_parser("serve")  # what spawn() runs
    serve_parser.add_argument("--idle-timeout", type=float,
                              default=float(os.environ.get("HDD_ROS2_DAEMON_IDLE", DEFAULT_IDLE_S)))
    serve_parser.add_argument("--empty-timeout", type=float,
                              default=float(os.environ.get("HDD_ROS2_DAEMON_EMPTY", DEFAULT_EMPTY_S)))
    args = parser.parse_args(argv)
    if args._verb == "serve":
        return serve(args.idle_timeout, args.empty_timeout)
    if args._verb == "status":
        print("The daemon is running" if is_running() else "The daemon is not running")
        return 0
    if args._verb == "start":
        if is_running():
            print("The daemon is already running")
            return 0
        if not _key_is_locked():
            spawn()
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not is_running():
            if time.monotonic() > deadline:
                print(f"The daemon did not start (see {_paths()[2]})", file=sys.stderr)
                return 1
            time.sleep(0.05)
        print("The daemon has been started")
        return 0
    if args._verb == "stop":
        if _exchange({"op": "stop", "protocol": PROTOCOL}, timeout=5.0) is None:
            print("The daemon is not running")
            return 0
        deadline = time.monotonic() + 10.0
        while os.path.exists(_paths()[0]) and time.monotonic() < deadline:
            time.sleep(0.05)
        print("The daemon has been stopped")
        return 0
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
