"""The live view against a running, recorded loop, through a real Foxglove WebSocket client.

`ros2 run hdd_tools live_view` runs as its own process; a client speaking the Foxglove WebSocket protocol
(hdd_tools.rostools.live_view.ws_client, on the `websockets` package) subscribes to every loop channel and to the
plot page's channel while a multi-process PD run is recorded. Each message received is decoded with mcap_ros2's
CDR decoder from the schema the server advertised (not with the project's own decoders) and compared with the
bag of the same run at the same sample index. The loop nodes run with display_rate:=RATE, so they mirror at most
RATE samples a second on /hdd/_display/* (hdd_common.display), the live view's only source: the client gets few of
the samples, each newer than the last, and the loop topics themselves have no reader but the recorder and the
peer node. Through the Parameters capability the client sets pd.kd (applied: the controller's log says so) and a
value out of range (refused with the node's own reason, value unchanged).
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from hdd_common.display import DISPLAY_PREFIX
from hdd_common.topics import COMMAND, MEASUREMENT
from hdd_tools.bag import read_series
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.graph_runner import RunFailed, run_graph
from hdd_tools.rostools.live_view.channels import LOOP_TYPES, PLOT_TOPIC
from hdd_tools.rostools.live_view.launch import start_live_view
from hdd_tools.rostools.live_view.parameters import split_name, to_ros
from hdd_tools.rostools.live_view.ws_client import FoxgloveClient

RATE = 20.0  # Hz: the nodes' display_rate, how often they mirror a sample for display
N = 30000
KD = "/hdd_controller.pd.kd"

# topic -> fields compared with the bag (all fields of each message but the stamp, compared separately)
FIELDS = {
    "/hdd/measurement": ("sample", "sample_time", "y"),
    "/hdd/command": ("sample", "sample_time", "u", "u_raw", "saturated"),
    "/hdd/plant_state": ("sample", "q", "q_dot", "z", "friction", "w_in", "w_out", "noise", "u_applied"),
    "/hdd/controller_state": ("sample", "qd", "qd_dot", "qd_ddot", "y", "e1", "e1_dot", "e2", "mu", "nn_output",
                              "weight_norm", "u_raw", "u"),
}


def _decoders(client: FoxgloveClient) -> dict:
    factory = DecoderFactory()
    out = {}
    for schema_id, topic in enumerate(LOOP_TYPES, start=1):  # the factory caches decoders by schema id
        ch = client.channels[topic]
        assert (ch["encoding"], ch["schemaEncoding"], ch["schemaName"]) == ("cdr", "ros2msg", LOOP_TYPES[topic])
        out[topic] = factory.decoder_for("cdr", Schema(id=schema_id, data=ch["schema"].encode(), encoding="ros2msg",
                                                       name=ch["schemaName"]))
    return out


class GraphObserver:
    """An rclpy node of the test's own that lists a topic's readers."""

    def __init__(self) -> None:
        import rclpy

        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node("test_live_view_observer", context=self.context)

    def readers(self, topic: str, expected: set[str], timeout: float = 60.0) -> set[str]:
        """The names of the nodes reading ``topic``, once they are ``expected`` or after ``timeout`` (discovery of
        a participant already up can take a DDS announcement period)."""
        deadline = time.monotonic() + timeout
        while True:
            names = {r.node_name for r in self.node.get_subscriptions_info_by_topic(topic)}
            if names == expected or time.monotonic() > deadline:
                return names
            time.sleep(0.1)

    def close(self) -> None:
        self.node.destroy_node()
        self.context.try_shutdown()


def test_foxglove_client_gets_the_bags_values_and_sets_parameters(ros_domain, tmp_path):
    observer = GraphObserver()
    live = start_live_view(tmp_path / "live_view.log", ["--port", "0", "--http-port", "-1"])
    outcome: dict = {}
    try:
        with FoxgloveClient(live.ws_url, timeout=60.0) as client:
            client.subscribe([*LOOP_TYPES, PLOT_TOPIC])
            decoders = _decoders(client)
            cfg = build_run_config("step", "pd", overrides=[f"num_samples:={N}", f"display_rate:={RATE}"])

            def run() -> None:
                try:
                    outcome["bag"] = run_graph(cfg, tmp_path / "run", record=True, timeout=240).bag
                except RunFailed as exc:
                    # A known start-up race of the loop nodes (seen without any live view too): the loop may start
                    # before the recorder holds every topic, so the bag misses the first samples and the runner
                    # says so. The bag is finalised all the same; what it holds is compared below.
                    outcome["error" if exc.bag is None or "does not hold" not in str(exc) else "incomplete"] = exc
                    outcome["bag"] = exc.bag
                except BaseException as exc:  # noqa: BLE001 - reported by the test thread
                    outcome["error"] = exc

            runner = threading.Thread(target=run)
            started = time.monotonic()
            runner.start()
            try:
                # The loop runs: decimated controller states arrive.
                client.wait_for(lambda: sum(m.topic == "/hdd/controller_state" for m in client.messages) >= 20,
                                "controller states", timeout=180)
                # The live view reads the mirrors only: the loop topics' readers are the peer node and the recorder.
                for loop_topic, peer in ((MEASUREMENT, "hdd_controller"), (COMMAND, "hdd_plant")):
                    readers = observer.readers(loop_topic, {peer, "rosbag2_recorder"})
                    assert readers == {peer, "rosbag2_recorder"}, (loop_topic, readers)
                mirror_readers = observer.readers(DISPLAY_PREFIX + "/controller_state", {"_live_view_readers"})
                assert mirror_readers == {"_live_view_readers"}
                assert client.get_parameters([KD]) == {KD: 1000.0}
                # Every node's parameters: a node busy in its loop may miss one listing's service deadline on a
                # loaded machine, so ask again until both nodes answered (bounded).
                deadline = time.monotonic() + 90
                everything = client.get_parameters([])
                while "/hdd_plant.inertia" not in everything and time.monotonic() < deadline:
                    everything = client.get_parameters([])
                assert "/hdd_plant.inertia" in everything and KD in everything
                assert not any(name.startswith("/live_view.") for name in everything)
                assert client.set_parameters({KD: 1500.0}) == {KD: 1500.0}
                # Out of range: refused by the node, with its reason, and nothing changed.
                assert client.set_parameters({KD: -5.0}) == {KD: 1500.0}
                client.wait_for(lambda: any("out of range" in s["message"] for s in client.statuses),
                                "status of the refused set")
                assert client.get_parameters([KD]) == {KD: 1500.0}
            finally:
                while runner.is_alive():
                    client.pump(0.2)
                runner.join()
                wall_time = time.monotonic() - started  # an upper bound of the run's duration
            client.pump(1.0)  # the last batches in flight
    finally:
        observer.close()
        assert live.stop() == 0, live.log.read_text()
    if "error" in outcome:
        raise outcome["error"]
    if "incomplete" in outcome:
        print(f"note: {outcome['incomplete']}")
    controller_log = (tmp_path / "run" / "logs" / "controller.log").read_text()
    assert "applied pd.kd=1500.0" in controller_log
    assert "pd.kd=-5.0" not in controller_log.replace("value: -5.0", "")

    series = read_series(outcome["bag"])
    received = {topic: [m for m in client.messages if m.topic == topic] for topic in (*LOOP_TYPES, PLOT_TOPIC)}
    for topic, fields in FIELDS.items():
        bag = series[topic]
        assert len(received[topic]) >= 20, f"{topic}: only {len(received[topic])} messages"
        row_of = {int(s): i for i, s in enumerate(bag["sample"])}
        # decimated for display: at most RATE per second of the run, each newer than the one before
        assert len(received[topic]) <= RATE * (wall_time + 5), (topic, len(received[topic]), wall_time)
        samples = [decoders[topic](m.payload).sample for m in received[topic]]
        assert all(b > a for a, b in zip(samples, samples[1:])), topic
        for message in received[topic]:
            decoded = decoders[topic](message.payload)
            if decoded.sample not in row_of and "incomplete" in outcome:
                continue  # a sample the recorder missed (see above)
            row = row_of[decoded.sample]
            for name in fields:
                assert getattr(decoded, name) == bag[name][row], (topic, name, decoded.sample)
            stamp_ns = decoded.stamp.sec * 1_000_000_000 + decoded.stamp.nanosec
            assert message.log_time == stamp_ns  # streamed at its simulated time
            assert stamp_ns == bag["stamp.sec"][row] * 1_000_000_000 + bag["stamp.nanosec"][row]
    assert set(series) >= set(LOOP_TYPES) and not any(t.startswith(DISPLAY_PREFIX) for t in series)  # not recorded

    # The plot page's batches: r, y, e, u of the controller state at the same samples.
    import json

    ctrl = series["/hdd/controller_state"]
    row_of = {int(s): i for i, s in enumerate(ctrl["sample"])}
    points = 0
    for message in received[PLOT_TOPIC]:
        batch = json.loads(message.payload)
        for k, t, r, y, e, u in zip(batch["sample"], batch["t"], batch["r"], batch["y"], batch["e"], batch["u"]):
            if k not in row_of and "incomplete" in outcome:
                continue
            row = row_of[k]
            assert (r, y, e, u) == (ctrl["qd"][row], ctrl["y"][row], ctrl["e1"][row], ctrl["u"][row])
            assert math.isclose(t, k * 5e-5, abs_tol=1e-9)
            points += 1
    assert points >= 20
    # e is the controller's own e1 = r - y (an independent check of the page's third curve)
    np.testing.assert_allclose(ctrl["e1"], ctrl["qd"] - ctrl["y"], atol=1e-15)


def test_parameter_names_and_types():
    assert split_name("/hdd_controller.pd.kd") == ("/hdd_controller", "pd.kd")
    for bad in ("pd.kd", "/hdd_controller", "/hdd_controller.", ""):
        with pytest.raises(ValueError, match="is not '/<node>.<parameter>'"):
            split_name(bad)
    from rclpy.parameter import Parameter

    # JSON loses 3000.0 -> 3000: typed back like the node's current value
    assert to_ros("pd.kd", 3000, 3).type_ == Parameter.Type.DOUBLE
    assert to_ros("pd.kd", 3000, 3).value == 3000.0
    assert to_ros("num_samples", 40.0, 2).value == 40 and to_ros("num_samples", 40.0, 2).type_ == Parameter.Type.INTEGER
    assert to_ros("controller_type", "pd", 4).value == "pd"
    # a bool stays a bool even for a double (the node refuses it with its own type message)
    assert to_ros("pd.kd", True, 3).type_ == Parameter.Type.BOOL
