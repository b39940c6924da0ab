"""A hidden rclpy node of a manager process calling the loop nodes' lifecycle and parameter services
(hdd_tools.rostools.managed_graph). It starts rclpy in a context of its own, spun in a thread."""
from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from typing import Any

from hdd_tools.rostools.graph_runner import RunFailed

TRANSITIONS = {"configure": 1, "cleanup": 2, "activate": 3, "deactivate": 4}
SERVICE_TIMEOUT = 30.0  # s: a node's parameter or lifecycle service that does not answer within this long is a failure


class NodeClient:
    """A hidden rclpy node in this process, spun in a thread, calling the nodes' parameter and lifecycle services.
    Its service clients are made once per node and kept: a new client would wait for discovery at every call."""

    def __init__(self, domain_id: int | None = None) -> None:
        """``domain_id``: the ROS domain of the nodes it calls (None: ROS_DOMAIN_ID's)."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"_hdd_study_{os.getpid()}", context=self.context,
                                      start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clients: dict[tuple[str, str], Any] = {}
        self.thread = threading.Thread(target=self._spin, name="managed-graph-client", daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:  # noqa: BLE001 - shut down under us
                if not self.context.ok():
                    return

    def _wait(self, future, what: str):
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(SERVICE_TIMEOUT) or future.result() is None:
            raise RunFailed(f"{what}: no answer within {SERVICE_TIMEOUT:g} s")
        return future.result()

    @staticmethod
    def _ready(ready: Callable[[], bool], what: str) -> None:
        deadline = time.monotonic() + SERVICE_TIMEOUT
        while not ready():  # matching happens in the middleware's threads: nothing to wait on but the graph
            if time.monotonic() > deadline:
                raise RunFailed(f"{what}: service not available after {SERVICE_TIMEOUT:g} s")
            time.sleep(0.005)

    def _client(self, node: str, kind: str) -> Any:
        key = (node, kind)
        if key not in self.clients:
            if kind == "parameters":
                from rclpy.parameter_client import AsyncParameterClient

                self.clients[key] = AsyncParameterClient(self.node, node)
            else:
                from lifecycle_msgs.srv import ChangeState, GetState

                srv = ChangeState if kind == "change_state" else GetState
                self.clients[key] = self.node.create_client(srv, f"{node}/{kind}")
        return self.clients[key]

    def transition(self, node: str, name: str) -> None:
        self.transitions([node], name)

    def transitions(self, nodes: list[str], name: str) -> None:
        """Transition ``name`` on every node at once (when their order does not matter), each answered."""
        for answered in [self.begin_transition(node, name) for node in nodes]:
            answered()

    def begin_transition(self, node: str, name: str) -> Callable[[], None]:
        """Request transition ``name`` of ``node``; returns the wait for its answer (raises RunFailed if refused)."""
        from lifecycle_msgs.srv import ChangeState

        client = self._client(node, "change_state")
        self._ready(client.service_is_ready, f"{node} {name}")
        request = ChangeState.Request()
        request.transition.id = TRANSITIONS[name]
        future = client.call_async(request)

        def answered() -> None:
            if not self._wait(future, f"{node} {name}").success:
                raise RunFailed(f"{node}: transition {name} refused (see its log)")
        return answered

    def state(self, node: str) -> str:
        from lifecycle_msgs.srv import GetState

        client = self._client(node, "get_state")
        self._ready(client.service_is_ready, f"{node} get_state")
        return self._wait(client.call_async(GetState.Request()), f"{node} get_state").current_state.label

    def set_parameters(self, node: str, values: dict[str, object]) -> None:
        self.begin_set_parameters(node, values)()

    def begin_set_parameters(self, node: str, values: dict[str, object]) -> Callable[[], None]:
        """Request ``values`` on ``node``; returns the wait for its answer (raises RunFailed if any is refused)."""
        from rclpy.parameter import Parameter

        client = self._client(node, "parameters")
        self._ready(client.services_are_ready, f"{node} parameters")
        params = [Parameter(name, value=value) for name, value in values.items()]
        future = client.set_parameters(params)

        def answered() -> None:
            results = self._wait(future, f"{node} set_parameters").results
            refused = [f"{p.name}: {r.reason}" for p, r in zip(params, results) if not r.successful]
            if refused:
                raise RunFailed(f"{node} refused parameters: {'; '.join(refused)}")
        return answered

    def close(self) -> None:
        import rclpy

        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
