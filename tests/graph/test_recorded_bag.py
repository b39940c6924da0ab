"""A bag written by a real node-graph run, read back by two independent readers, and the recorder's
finalisation on SIGINT/SIGTERM."""
from __future__ import annotations

import os
import signal
import subprocess
import sys

import numpy as np
import pytest
import yaml
from hdd_tools.rostools.graph_runner import run_graph
from hdd_tools.engine.run_config import build_run_config
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

N = 300
LOOP = ("/hdd/measurement", "/hdd/command", "/hdd/plant_state", "/hdd/controller_state", "/clock")


@pytest.fixture(scope="module")
def real_bag(tmp_path_factory):
    from hdd_tools.rostools.ros_domain import take_free_domain

    domain, fd = take_free_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    cfg = build_run_config("disturbance", "rise_nn", overrides=[f"num_samples:={N}"])
    result = run_graph(cfg, tmp_path_factory.mktemp("rec") / "run", timeout=120)
    os.close(fd)
    return cfg, result.bag


def test_rosbags_reads_the_real_bag_with_our_types_from_the_stored_definitions(real_bag):
    from rosbags.highlevel import AnyReader

    cfg, bag = real_bag
    counts: dict[str, int] = {}
    u = []
    with AnyReader([bag]) as reader:
        for connection, _t, raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == "/hdd/controller_state":
                msg = reader.deserialize(raw, connection.msgtype)
                u.append(msg.u)
                assert msg.controller_type == "rise_nn" and len(msg.weights) == 28
    assert all(counts[t] == N for t in LOOP)
    assert np.all(np.abs(u) <= 3.0) and len(u) == N


def test_mcap_ros2_decodes_the_real_bag_and_its_records(real_bag):
    cfg, bag = real_bag
    counts: dict[str, int] = {}
    samples = []
    with open(bag / "bag_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, _message, decoded in reader.iter_decoded_messages(topics=list(LOOP)):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
            assert yaml.safe_load(channel.metadata["offered_qos_profiles"])[0]["reliability"] == "reliable"
            if channel.topic == "/hdd/measurement":
                samples.append(decoded.sample)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        summary = reader.get_summary()
    assert all(counts[t] == N for t in LOOP)
    assert samples == list(range(N))
    assert summary.statistics.message_count >= 5 * N and summary.chunk_indexes
    # What the run was, stored in the bag: every parameter, the seed, scenario, version.
    info = metadata["run_info"]
    assert info["scenario"] == "disturbance" and info["seed"] == str(cfg.plant["noise.seed"])
    assert info["plant.output_disturbance.amplitude"] == "3e-07" and "project_version" in info
    assert "serialized_metadata" in metadata["rosbag2"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["custom_data"]["controller.rise.ks"] == "1850.0"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_finalises_the_recording(ros_domain, tmp_path, sig):
    bag = tmp_path / "bag"
    rec = subprocess.Popen([sys.executable, "-m", "hdd_tools.standins.recorder_node", "/chatter", "-o", str(bag)],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    pub = subprocess.Popen([sys.executable, "-c", (
        "import rclpy, time\nfrom rclpy.duration import Duration\nfrom std_msgs.msg import String\nrclpy.init()\n"
        "n = rclpy.create_node('talker')\np = n.create_publisher(String, '/chatter', 10)\n"
        # Events, not times: publish once the recorder is matched, exit once it acknowledged everything.
        "deadline = time.monotonic() + 60\n"
        "while p.get_subscription_count() < 1 and time.monotonic() < deadline:\n    time.sleep(0.01)\n"
        "for i in range(400):\n    p.publish(String(data=f'hello {i}'))\n    time.sleep(0.005)\n"
        "p.wait_for_all_acked(Duration(seconds=30))\n")])
    try:
        assert pub.wait(120) == 0
        rec.send_signal(sig)
        out, _ = rec.communicate(timeout=20)
    finally:
        for p in (rec, pub):
            if p.poll() is None:
                p.kill()
    assert rec.returncode == 0, out
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    count = meta["topics_with_message_count"][0]["message_count"]
    assert count == 400  # published after matching, acknowledged before the signal: complete and finalised
    with open(bag / "bag_0.mcap", "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == meta["message_count"]
