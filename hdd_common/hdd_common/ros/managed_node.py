"""The lifecycle of the loop nodes (imports rclpy): plant and controller are managed nodes, as ros2_control's are.

unconfigured --configure--> inactive (parameters read and validated, loop topics created) --activate--> active (the
loop runs) --deactivate--> inactive --cleanup--> unconfigured; shutdown from any of them. With `autostart` (the
default, what `ros2 run` gives) a node configures and activates itself at start-up, and a refused configuration
is a start-up error (one line, exit 2). States and transitions: `ros2 lifecycle get|list|set` (docs/lifecycle.md).
"""
from __future__ import annotations

from collections.abc import Callable

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.subscription import Subscription
from rclpy.task import Future

from hdd_common.ros.ros_runtime import StartupError

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE


class ManagedLoopNode(LifecycleNode):
    """A loop node: ``done`` gives the process's exit code; subclasses implement configure_loop / activate_loop /
    deactivate_loop / cleanup_loop (StartupError from configure_loop refuses the configuration with its reason)."""

    def __init__(self, node_name: str, **node_kwargs) -> None:
        super().__init__(node_name, **node_kwargs)
        self.done = Future()
        self.refusal: str | None = None  # why the last configure was refused

    def start(self, autostart: bool) -> None:
        """Configure and activate now (autostart), raising StartupError with the reason if either is refused."""
        if not autostart:
            self.get_logger().info("unconfigured; waiting for `ros2 lifecycle set "
                                   f"{self.get_fully_qualified_name()} configure` (autostart:=false)")
            return
        if self.trigger_configure() != SUCCESS:
            raise StartupError(self.refusal or "configure failed")
        if self.trigger_activate() != SUCCESS:
            raise StartupError(self.refusal or "activate failed")

    def destroy_node(self) -> None:
        """rclpy's LifecycleNode keeps its state machine (which holds the node handle) until garbage collection, so
        the node's participant and its Fast-DDS shared-memory files outlived destroy_node: the state machine's
        services go with the node's, then the state machine itself, then the node."""
        super().destroy_node()
        self._state_machine.destroy_when_not_in_use()

    @property
    def lifecycle_state(self) -> str:
        return self._state_machine.current_state[1]

    # --- transitions (rclpy.lifecycle): each calls the subclass's part
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = self._refusable("configure", self.configure_loop)
        if result is SUCCESS:
            self.refusal = None
        return result

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._refusable("activate", self.activate_loop)

    def _refusable(self, transition: str, step: Callable[[], None]) -> TransitionCallbackReturn:
        """Run a transition's part; a StartupError refuses the transition (logged, kept in ``refusal``)."""
        try:
            step()
        except StartupError as exc:
            self.refusal = str(exc)
            self.get_logger().error(f"{transition} refused: {exc}")
            return FAILURE
        return SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.deactivate_loop()
        return SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.cleanup_loop()
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if state.label == "active":
            self.deactivate_loop()
        if state.label in ("active", "inactive"):
            self.cleanup_loop()
        if not self.done.done():
            self.done.set_result(0)
        return SUCCESS

    def configure_loop(self) -> None:
        raise NotImplementedError

    def activate_loop(self) -> None:
        raise NotImplementedError

    def deactivate_loop(self) -> None:
        raise NotImplementedError

    def cleanup_loop(self) -> None:
        raise NotImplementedError


def destroy_loop_entities(node: LifecycleNode, *entities: object) -> None:
    """Destroy the DDS side of loop publishers (hdd_common.ros.loop_transport.LoopPublisher) and subscriptions made by a
    configure (in-process bus ones have none: composed runs never clean up)."""
    for entity in entities:
        if entity is None:
            continue
        for pub in (getattr(entity, "publisher", None), getattr(entity, "_mirror", None)):
            if pub is not None:
                node.destroy_publisher(pub)
        if isinstance(entity, Subscription):
            node.destroy_subscription(entity)
