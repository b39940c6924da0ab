"""Helpers of the graph verbs (param.py, topic.py, node.py): the CLI node, node discovery and parameter calls.

Mirrors ros2cli's DirectNode + ros2node.api (get_node_names, wait_for_node) + ros2param.api (Jazzy), calling the
remote node's standard parameter services through rclpy.parameter_client.AsyncParameterClient.
The CLI node's executor spins in a background thread, so that callers only wait for futures: the same code serves
one direct call (one short-lived node) and many concurrent requests in the daemon (daemon.py, one long-lived node).
Errors a user can cause are raised as CliError(message): param.main prints the message to stderr and returns 1,
as ros2cli does with a verb's returned string or a RuntimeError.
"""
from __future__ import annotations

import os
import sys
import threading
import time
from dataclasses import dataclass

import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter_client import AsyncParameterClient
from rclpy.signals import SignalHandlerOptions

from hdd_tools.standins.ros2cli_lite.discovery import wait_settled

HIDDEN_NODE_PREFIX = "_"  # rclpy.node.HIDDEN_NODE_PREFIX

TYPE_STRINGS = {  # ros2param.api.get_parameter_type_string
    ParameterType.PARAMETER_BOOL: "boolean",
    ParameterType.PARAMETER_INTEGER: "integer",
    ParameterType.PARAMETER_DOUBLE: "double",
    ParameterType.PARAMETER_STRING: "string",
    ParameterType.PARAMETER_BYTE_ARRAY: "byte array",
    ParameterType.PARAMETER_BOOL_ARRAY: "boolean array",
    ParameterType.PARAMETER_INTEGER_ARRAY: "integer array",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "double array",
    ParameterType.PARAMETER_STRING_ARRAY: "string array",
    ParameterType.PARAMETER_NOT_SET: "not set",
}


class CliError(Exception):
    """A user-facing failure: its text goes to stderr, the exit code is 1."""


@dataclass(frozen=True, order=True)
class NodeName:  # ros2node.api.NodeName
    full_name: str
    namespace: str
    name: str


def get_absolute_node_name(node_name: str | None) -> str | None:
    if not node_name:
        return None
    return node_name if node_name.startswith("/") else "/" + node_name


def parse_node_name(full_name: str) -> NodeName:
    namespace, _, name = full_name.rpartition("/")
    return NodeName(full_name, namespace or "/", name)


def get_node_names(node, include_hidden_nodes: bool = False) -> list[NodeName]:
    names = []
    for name, namespace in node.get_node_names_and_namespaces():
        if not include_hidden_nodes and name.startswith(HIDDEN_NODE_PREFIX):
            continue
        full = namespace + name if namespace.endswith("/") else f"{namespace}/{name}"
        names.append(NodeName(full, namespace, name))
    return names


def wait_for_node(node, full_name: str, include_hidden_nodes: bool, timeout: float) -> bool:
    """Poll the graph until `full_name` shows up (daemon-less discovery), for at most `timeout` seconds."""
    deadline = time.monotonic() + max(timeout, 0.0)
    while True:
        if full_name in {n.full_name for n in get_node_names(node, include_hidden_nodes)}:
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)


class CliNode:
    """Context manager: rclpy on a fresh context, one hidden node without parameter services, spun in a thread."""

    def __init__(self, name_prefix: str = "_ros2cli_lite") -> None:
        self.context = Context()
        self.node = None
        self.name = f"{name_prefix}_{os.getpid()}"
        self.started = time.monotonic()
        self._clients: dict[str, AsyncParameterClient] = {}
        self._clients_lock = threading.Lock()
        self._settle_lock = threading.Lock()
        self._settled = threading.Event()

    def __enter__(self):
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(
            self.name, context=self.context, start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = threading.Thread(target=self._spin, name="ros2cli_lite_spin", daemon=True)
        self._spinner.start()
        return self

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception as exc:  # noqa: BLE001 - a failing callback must not stop the spinning (and the daemon)
                if not self.context.ok():
                    return  # shut down under us
                print(f"ros2cli_lite: a callback failed: {type(exc).__name__}: {exc}", file=sys.__stderr__)

    def wait_discovered(self, spin_time: float | None = None) -> None:
        """Wait until this node's discovery of the graph settled (discovery.py), at least `spin_time` seconds since
        the node started when given (ros2cli's --spin-time); once settled (a warm daemon) at once."""
        if self._settled.is_set():
            return
        with self._settle_lock:
            if not self._settled.is_set():
                wait_settled(self.node, self.started, spin_time)
                self._settled.set()

    def param_client(self, node_name: str, service_timeout: float | None) -> ParamClient:
        """A ParamClient for a remote node; its rclpy clients are made once per node and reused (the daemon keeps
        their discovered services)."""
        with self._clients_lock:
            client = self._clients.get(node_name)
            if client is None:
                client = self._clients[node_name] = AsyncParameterClient(self.node, node_name)
        return ParamClient(self, node_name, client, service_timeout)

    def __exit__(self, *exc) -> None:
        rclpy.try_shutdown(context=self.context)
        self._spinner.join(timeout=2.0)
        self.executor.shutdown(timeout_sec=1.0)  # bounded: a callback stuck in a dead peer's service call
        self.node.destroy_node()


class ParamClient:
    """ros2param.api's call_* functions for one remote node (AsyncParameterClient; the CLI node spins)."""

    def __init__(self, cli: CliNode, node_name: str, client: AsyncParameterClient,
                 service_timeout: float | None = None) -> None:
        self.cli = cli
        self.node_name = node_name
        self.client = client
        self.service_timeout = service_timeout

    def _wait_ready(self) -> None:
        # ros2param.api's busy_wait: up to 5 s for the services to be discovered, polled (not a fixed spin)
        deadline = time.monotonic() + 5.0
        while not self.client.services_are_ready():
            if time.monotonic() >= deadline:
                raise CliError("Could not reach parameter services")
            time.sleep(0.005)

    def _call(self, what: str, make_future):
        self._wait_ready()
        future = make_future()
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(self.service_timeout):
            future.cancel()
            raise CliError(f"Exception while calling {what} service of node '{self.node_name}': "
                           f"no response within {self.service_timeout} s")
        response = future.result()
        if response is None:
            raise CliError(f"Exception while calling service of node '{self.node_name}': {future.exception()}")
        return response

    def list(self, prefixes: list[str] | None = None) -> list[str]:
        return list(self._call("list_parameters", lambda: self.client.list_parameters(prefixes=prefixes)).result.names)

    def get(self, names: list[str]):
        return self._call("get_parameters", lambda: self.client.get_parameters(names))

    def set(self, parameters):
        return self._call("set_parameters", lambda: self.client.set_parameters(parameters))

    def describe(self, names: list[str]):
        return self._call("describe_parameters", lambda: self.client.describe_parameters(names))
