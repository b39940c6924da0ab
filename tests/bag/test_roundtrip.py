"""Write synthetic bags, read them back with our reader, rosbags and mcap_ros2."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from hdd_tools.bag import (
    BagExistsError, BagWriter, message_definition, open_bag, qos_profile, read_series,
)

CS = "/hdd/controller_state"


def _mcap(bag_dir: Path) -> Path:
    return bag_dir / f"{bag_dir.name}_0.mcap"


def _decoded(bag_dir: Path) -> dict[str, list[object]]:
    out: dict[str, list[object]] = {}
    with open(_mcap(bag_dir), "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append(decoded)
    return out


def test_layout_and_metadata_yaml(run_bag: tuple[Path, dict]) -> None:
    bag_dir, _ = run_bag
    assert sorted(p.name for p in bag_dir.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["message_count"] == 1600
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["files"][0]["message_count"] == 1600
    assert info["custom_data"] == {"scenario": "step", "controller_type": "rise_nn"}
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["duration"]["nanoseconds"] == 399 * 100_000 + 30
    topic = info["topics_with_message_count"][0]
    qos = topic["topic_metadata"]["offered_qos_profiles"][0]
    assert qos["reliability"] == "reliable" and qos["history"] == "keep_last"
    assert qos["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert topic["topic_metadata"]["type_description_hash"].startswith("RIHS01_")


def test_mcap_records(run_bag: tuple[Path, dict]) -> None:
    bag_dir, _ = run_bag
    with open(_mcap(bag_dir), "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 1600
        assert len(summary.chunk_indexes) > 1
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert qos[0]["depth"] == 100
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert "serialized_metadata" in records["rosbag2"]
    assert yaml.safe_load(records["rosbag2"]["serialized_metadata"])[
        "rosbag2_bagfile_information"]["message_count"] == 1600
    assert records["run_info"]["scenario"] == "step"


def test_our_reader(run_bag: tuple[Path, dict]) -> None:
    bag_dir, truth = run_bag
    bag = open_bag(bag_dir)
    assert not bag.truncated and bag.message_count == 1600
    assert {t.name: t.count for t in bag.topics.values()} == {
        "/hdd/command": 400, CS: 400, "/hdd/measurement": 400, "/hdd/plant_state": 400}
    assert bag.topics[CS].type == "hdd_interfaces/msg/ControllerState"
    assert bag.topics[CS].offered_qos_profiles[0]["depth"] == 100
    assert bag.custom_data["scenario"] == "step"
    msgs = list(bag.messages())
    assert [m.log_time for m in msgs] == sorted(m.log_time for m in msgs)
    assert msgs[0].topic == "/hdd/measurement" and msgs[0].publish_time == msgs[0].log_time - 5
    late = list(bag.messages(topics=CS, start_offset_ns=200 * 100_000))
    assert len(late) == 200 and {m.topic for m in late} == {CS}
    # a single .mcap file opens too, with custom data from the sibling metadata.yaml
    assert open_bag(_mcap(bag_dir)).custom_data == bag.custom_data
    series = read_series(bag)
    np.testing.assert_array_equal(series[CS]["y"], truth["y"])
    np.testing.assert_array_equal(series[CS]["weights"], truth["weights"])
    np.testing.assert_allclose(series[CS]["t"], truth["t"], atol=1e-12)


def test_rosbags_anyreader(run_bag: tuple[Path, dict]) -> None:
    from rosbags.highlevel import AnyReader

    bag_dir, truth = run_bag
    counts: dict[str, int] = {}
    ys = []
    with AnyReader([bag_dir]) as reader:  # types registered from the bag's ros2msg schemas
        assert reader.message_count == 1600
        for connection, _ts, raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == CS:
                msg = reader.deserialize(raw, connection.msgtype)
                ys.append(msg.y)
                assert msg.controller_type == "rise_nn"
    assert counts == {t: 400 for t in ("/hdd/command", CS, "/hdd/measurement", "/hdd/plant_state")}
    np.testing.assert_array_equal(np.array(ys), truth["y"])


def test_read_series_equals_mcap_ros2(run_bag: tuple[Path, dict]) -> None:
    bag_dir, _ = run_bag
    series = read_series(bag_dir)
    decoded = _decoded(bag_dir)
    for topic, msgs in decoded.items():
        cols = series[topic]
        for name in msgs[0].__slots__:
            value = getattr(msgs[0], name)
            if name == "stamp":
                np.testing.assert_array_equal(cols["stamp.sec"], [m.stamp.sec for m in msgs])
                np.testing.assert_array_equal(cols["stamp.nanosec"],
                                              [m.stamp.nanosec for m in msgs])
            elif isinstance(value, (list, tuple)):
                np.testing.assert_array_equal(cols[name], np.array([getattr(m, name) for m in msgs]))
            else:
                assert list(cols[name]) == [getattr(m, name) for m in msgs], (topic, name)


def test_ragged_and_odd_strings_equal_mcap_ros2(tmp_path: Path, synth: SimpleNamespace) -> None:
    """Variable string lengths and weight counts exercise the per-message cursor path."""
    typ = "hdd_interfaces/msg/ControllerState"
    enc = synth.encoders()[typ]
    bag_dir = tmp_path / "ragged"
    rng = np.random.default_rng(3)
    with BagWriter(bag_dir, chunk_size=2048, msg_search_paths=synth.MSG_PATHS) as bag:
        bag.add_topic(CS, typ, [qos_profile()])
        for i in range(60):
            msg = {f: float(rng.normal()) for f in (
                "qd", "qd_dot", "qd_ddot", "y", "e1", "e1_dot", "e2", "mu", "nn_output",
                "weight_norm", "u_raw", "u")}
            msg.update(stamp={"sec": i, "nanosec": 7 * i}, sample=i,
                       controller_type="x" * (i % 9), weights=list(rng.normal(size=i % 4)))
            bag.write(CS, enc(msg), i, i)
    cols = read_series(bag_dir)[CS]
    msgs = _decoded(bag_dir)[CS]
    assert list(cols["controller_type"]) == [m.controller_type for m in msgs]
    np.testing.assert_array_equal(cols["u"], [m.u for m in msgs])
    np.testing.assert_array_equal(cols["u_raw"], [m.u_raw for m in msgs])
    for row, m in zip(cols["weights"], msgs):
        np.testing.assert_array_equal(row[: len(m.weights)], m.weights)
        assert np.all(np.isnan(row[len(m.weights):]))


def test_zstd_chunks_round_trip(tmp_path: Path, synth: SimpleNamespace) -> None:
    typ = "hdd_interfaces/msg/Measurement"
    enc = synth.encoders()[typ]
    with BagWriter(tmp_path / "z", compression="zstd", msg_search_paths=synth.MSG_PATHS) as bag:
        bag.add_topic("/m", typ, [qos_profile()])
        for i in range(100):
            bag.write("/m", enc({"stamp": {"sec": 0, "nanosec": i}, "sample": i,
                                 "sample_time": 1e-4, "y": i * 0.5}), i, i)
    cols = read_series(tmp_path / "z")["/m"]
    np.testing.assert_array_equal(cols["y"], np.arange(100) * 0.5)
    assert cols["sample"].dtype == np.uint64


def test_refuses_non_empty_dir(tmp_path: Path) -> None:
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "x").write_text("x")
    with pytest.raises(BagExistsError, match="already exists"):
        BagWriter(tmp_path / "b")
    BagWriter(tmp_path / "empty_ok").close()  # a new (or empty) directory is fine


def test_empty_sequence_is_not_aligned(tmp_path: Path) -> None:
    """CDR aligns sequence elements only when there are some: an int32 after an empty float64[]
    sits right after the count, after a non-empty one it follows the 8-aligned elements."""
    from mcap_ros2._dynamic import serialize_dynamic

    pkg = tmp_path / "share" / "tpkg" / "msg"
    pkg.mkdir(parents=True)
    (pkg / "Odd.msg").write_text("uint8 x\nfloat64[] a\nint32 b\nstring s\nuint16 c\n")
    typ = "tpkg/msg/Odd"
    with BagWriter(tmp_path / "odd", msg_search_paths=[tmp_path]) as bag:
        bag.add_topic("/odd", typ, [qos_profile()])
        enc = serialize_dynamic(typ, message_definition(typ, [tmp_path]))[typ]
        for i in range(6):
            bag.write("/odd", enc({"x": i, "a": [0.5] * (i % 2), "b": -i, "s": "ab"[: i % 3],
                                   "c": 7 * i}), i, i)
    cols = read_series(tmp_path / "odd")["/odd"]
    msgs = _decoded(tmp_path / "odd")["/odd"]
    assert list(cols["b"]) == [m.b for m in msgs]
    assert list(cols["c"]) == [m.c for m in msgs]
    assert list(cols["s"]) == [m.s for m in msgs]
