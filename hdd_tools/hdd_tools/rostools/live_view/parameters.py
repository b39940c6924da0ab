"""The Parameters capability: Foxglove's parameter panel gets and sets the nodes' ROS parameters.

Names follow foxglove_bridge: ``<full node name>.<parameter name>`` (``/hdd_controller.pd.kd``). Every get and
set goes to the node's own ``get_parameters`` / ``set_parameters`` services, so a set is validated by the node
(descriptor range, type, the node's consistency checks) exactly as `ros2 param set` is; a refused one leaves the
node untouched and its reason is sent to the client as a warning status (as foxglove_bridge does). The values
returned are those the node holds after the call.

The WebSocket server calls these from its own threads; the service calls run on a node and executor of their own,
one call at a time (a lock), while the main executor keeps streaming.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable

import foxglove
from rcl_interfaces.msg import ParameterType as RosType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

SEPARATOR = "."  # foxglove_bridge's PARAM_SEP
SERVICE_TIMEOUT = 5.0  # s, per call (the node may be busy with a sample burst; `ros2 param` waits as long)


def split_name(full_name: str) -> tuple[str, str]:
    """('/node', 'param.name') of '/node.param.name'; ValueError when there is no node part."""
    node, sep, param = full_name.partition(SEPARATOR)
    if not sep or not node.startswith("/") or not param:
        raise ValueError(f"parameter name {full_name!r} is not '/<node>{SEPARATOR}<parameter>'")
    return node, param


def to_foxglove(node: str, name: str, value_msg) -> foxglove.Parameter:  # rcl_interfaces ParameterValue
    """A Foxglove Parameter of one ROS parameter value (doubles keep their type even when whole)."""
    full = f"{node}{SEPARATOR}{name}"
    value = parameter_value_to_python(value_msg)
    if value_msg.type == RosType.PARAMETER_NOT_SET:
        return foxglove.Parameter(full)
    if value_msg.type == RosType.PARAMETER_DOUBLE:
        return foxglove.Parameter(full, value=float(value), type=foxglove.ParameterType.Float64)
    if value_msg.type == RosType.PARAMETER_DOUBLE_ARRAY:
        return foxglove.Parameter(full, value=[float(v) for v in value], type=foxglove.ParameterType.Float64Array)
    if value_msg.type == RosType.PARAMETER_BYTE_ARRAY:
        return foxglove.Parameter(full, value=bytes(b[0] if isinstance(b, bytes) else b for b in value),
                                  type=foxglove.ParameterType.ByteArray)
    return foxglove.Parameter(full, value=list(value) if isinstance(value, (list, tuple)) else value)


def to_ros(name: str, value: object, current_type: int | None) -> RosParameter:
    """The ROS parameter to set from a client's value, typed like the node's current value where the JSON wire
    lost the type (3000 for a double 3000.0); anything else is passed as it is, for the node to judge."""
    if current_type == RosType.PARAMETER_DOUBLE and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    elif current_type == RosType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list):
        value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    elif current_type == RosType.PARAMETER_INTEGER and isinstance(value, float) and value.is_integer():
        value = int(value)
    return RosParameter(name, value=value)


class ParameterBridge:
    """Get/set the parameters of the graph's nodes for the WebSocket server's Parameters capability."""

    def __init__(self, node: Node, status: Callable[[str], None], exclude: set[str]) -> None:
        """``node``: a node of its own (not spun elsewhere); ``status``: sends a warning line to the clients;
        ``exclude``: full names of nodes not to offer (the live view's own)."""
        self.node = node
        self.status = status
        self.exclude = set(exclude)
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.clients: dict[str, AsyncParameterClient] = {}
        self.types: dict[str, int] = {}  # full name -> ROS type of the last value seen
        self.lock = threading.Lock()

    def close(self) -> None:
        self.executor.shutdown()

    def nodes(self) -> list[str]:
        """Full names of the visible nodes (hidden ones, starting with '_', and excluded ones left out)."""
        names = []
        for name, namespace in self.node.get_node_names_and_namespaces():
            full = (namespace.rstrip("/") + "/" + name)
            if not name.startswith("_") and full not in self.exclude:
                names.append(full)
        return sorted(set(names))

    def _call(self, node_name: str, what: str, make_future: Callable):  # a service response
        client = self.clients.get(node_name)
        if client is None:
            client = self.clients[node_name] = AsyncParameterClient(self.node, node_name)
        deadline = time.monotonic() + SERVICE_TIMEOUT
        while not client.services_are_ready():
            if time.monotonic() > deadline:
                raise TimeoutError(f"{node_name}: parameter services not reachable")
            self.executor.spin_once(timeout_sec=0.05)
        future = make_future(client)
        self.executor.spin_until_future_complete(future, timeout_sec=max(deadline - time.monotonic(), 0.5))
        if not future.done() or future.result() is None:
            future.cancel()
            raise TimeoutError(f"{node_name}: no answer from {what} within {SERVICE_TIMEOUT:g} s")
        return future.result()

    def _get_node(self, node_name: str, names: list[str] | None) -> list[foxglove.Parameter]:
        if names is None:
            names = list(self._call(node_name, "list_parameters", lambda c: c.list_parameters()).result.names)
        values = self._call(node_name, "get_parameters", lambda c: c.get_parameters(names)).values
        out = []
        for name, value in zip(names, values):
            self.types[f"{node_name}{SEPARATOR}{name}"] = value.type
            out.append(to_foxglove(node_name, name, value))
        return out

    def get(self, full_names: list[str]) -> list[foxglove.Parameter]:
        """The named parameters (every parameter of every node when empty); unreachable ones are reported."""
        with self.lock:
            wanted: dict[str, list[str] | None] = {}
            if not full_names:
                wanted = {node: None for node in self.nodes()}
            for full in full_names:
                try:
                    node, name = split_name(full)
                except ValueError as exc:
                    self.status(str(exc))
                    continue
                listed = wanted.setdefault(node, [])
                if listed is not None:
                    listed.append(name)
            out: list[foxglove.Parameter] = []
            for node, names in wanted.items():
                try:
                    out += self._get_node(node, names)
                except TimeoutError as exc:
                    self.status(str(exc))
            return out

    def set(self, parameters: list[foxglove.Parameter]) -> list[foxglove.Parameter]:
        """Set each through its node's set_parameters; refusals go to the clients as status lines. Returns the
        values the nodes hold afterwards."""
        with self.lock:
            by_node: dict[str, list[RosParameter]] = {}
            for param in parameters:
                try:
                    node, name = split_name(param.name)
                    ros = to_ros(name, param.get_value(), self.types.get(param.name))
                except (ValueError, TypeError) as exc:
                    self.status(f"{param.name}: {exc}")
                    continue
                by_node.setdefault(node, []).append(ros)
            out: list[foxglove.Parameter] = []
            for node, ros_params in by_node.items():
                try:
                    results = self._call(node, "set_parameters", lambda c: c.set_parameters(ros_params)).results  # noqa: B023 - called within this iteration
                    for ros, result in zip(ros_params, results):
                        if not result.successful:
                            self.status(f"Setting {node}{SEPARATOR}{ros.name} failed: {result.reason}")
                    out += self._get_node(node, [p.name for p in ros_params])
                except TimeoutError as exc:
                    self.status(str(exc))
            return out
