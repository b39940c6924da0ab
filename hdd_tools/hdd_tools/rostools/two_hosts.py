"""Plant and controller on two "hosts": two Linux network namespaces joined by a veth pair (needs root).

    host A (namespace <prefix>a, 10.231.0.1/24): plant (and the recorder)
    host B (namespace <prefix>b, 10.231.0.2/24): controller
    A --- veth pair --- B   (each side also has lo up and a default route through its veth, like a real machine)

DDS goes over UDP only: FASTDDS_BUILTIN_TRANSPORTS=UDPv4 turns Fast DDS's shared-memory transport off (the two
namespaces share /dev/shm, so without it the loop could bypass the network). Discovery is set up as a user would on
two computers on one network: ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, and with ``discovery="static"`` also
ROS_STATIC_PEERS=<the other host's address> (for networks where multicast does not pass). docs/two-hosts.md has the
recipe for two real machines.

    with TwoHosts() as hosts:                        # creates the namespaces; always deletes them
        run_graph(cfg, run_dir, wrap=hosts.wrap)     # each node started through `ip netns exec`

No rclpy import here.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from dataclasses import dataclass, field

SUBNET = "10.231.0"
ADDRESS = {"a": f"{SUBNET}.1", "b": f"{SUBNET}.2"}
HOST_OF = {"plant": "a", "recorder": "a", "controller": "b"}  # process name (graph_runner) -> host
DISCOVERY_MODES = ("subnet", "static")


class TwoHostsError(RuntimeError):
    """The namespaces could not be set up (not root, no `ip`, ...): one line saying why."""


def _ip(*args: str) -> None:
    try:
        done = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.SubprocessError) as exc:
        raise TwoHostsError(f"ip {' '.join(args)}: {exc}") from None
    if done.returncode != 0:
        raise TwoHostsError(f"ip {' '.join(args)}: {done.stderr.strip() or f'exit code {done.returncode}'}")


def namespaces() -> set[str]:
    """Names of the network namespaces that exist now."""
    try:
        out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return set()
    return {line.split()[0] for line in out.splitlines() if line.strip()}


def host_env(host: str, discovery: str = "static") -> dict[str, str]:
    """The variables a node on ``host`` ('a' or 'b') gets: UDP-only DDS and the discovery settings."""
    if discovery not in DISCOVERY_MODES:
        raise ValueError(f"discovery must be one of {DISCOVERY_MODES}, got {discovery!r}")
    other = ADDRESS["b" if host == "a" else "a"]
    env = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    if discovery == "static":
        env["ROS_STATIC_PEERS"] = other
    return env


@dataclass
class TwoHosts:
    """Context manager owning two network namespaces and their veth pair (unique names per instance)."""

    discovery: str = "static"
    prefix: str = field(default_factory=lambda: f"hdd{os.getpid() % 100000}{uuid.uuid4().hex[:4]}")

    def __post_init__(self) -> None:
        if self.discovery not in DISCOVERY_MODES:
            raise ValueError(f"discovery must be one of {DISCOVERY_MODES}, got {self.discovery!r}")
        self.ns = {"a": f"{self.prefix}a", "b": f"{self.prefix}b"}
        self.veth = {"a": f"{self.prefix}va"[:15], "b": f"{self.prefix}vb"[:15]}
        self.created: list[str] = []

    def __enter__(self) -> TwoHosts:
        if shutil.which("ip") is None:
            raise TwoHostsError("the `ip` command (iproute2) is not installed")
        if os.geteuid() != 0:
            raise TwoHostsError("network namespaces need root (CAP_NET_ADMIN); run as root, e.g. in the CI")
        try:
            for host in ("a", "b"):
                _ip("netns", "add", self.ns[host])
                self.created.append(self.ns[host])
            _ip("link", "add", self.veth["a"], "type", "veth", "peer", "name", self.veth["b"])
            for host in ("a", "b"):
                ns, dev = self.ns[host], self.veth[host]
                _ip("link", "set", dev, "netns", ns)
                _ip("-n", ns, "addr", "add", f"{ADDRESS[host]}/24", "dev", dev)
                _ip("-n", ns, "link", "set", "lo", "up")
                _ip("-n", ns, "link", "set", dev, "up")
                # A real machine has a default route; multicast discovery (SUBNET) needs one to send on.
                _ip("-n", ns, "route", "add", "default", "dev", dev)
        except BaseException:
            self.remove()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.remove()

    def remove(self) -> None:
        """Delete the namespaces (their veth ends go with them); never raises."""
        for ns in reversed(self.created):
            try:
                _ip("netns", "del", ns)
            except TwoHostsError:
                pass
        self.created.clear()

    def wrap(self, name: str, cmd: list[str]) -> list[str]:
        """graph_runner's hook: start process ``name`` on its host (exec'd, so signals reach the node)."""
        host = HOST_OF.get(name, "a")
        variables = [f"{k}={v}" for k, v in host_env(host, self.discovery).items()]
        return ["ip", "netns", "exec", self.ns[host], "env", *variables, *cmd]
