"""BagWriter: rosbag2 layout, MCAP ros2 profile, metadata.yaml, splitting, chunk bounds."""
from __future__ import annotations

import re

import pytest
import yaml

pytest.importorskip("rclpy")
from mcap.reader import make_reader  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from car_bag import qos as qos_yaml  # noqa: E402
from car_bag import reader, schemas  # noqa: E402
from car_bag.writer import BagWriter  # noqa: E402

OFFER = {"history": "unknown", "depth": 0, "reliability": "reliable", "durability": "transient_local",
         "deadline": {"sec": 9223372036, "nsec": 854775807},
         "lifespan": {"sec": 9223372036, "nsec": 854775807}, "liveliness": "automatic",
         "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
         "avoid_ros_namespace_conventions": False}


def odom(k: int) -> Odometry:
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
    m.pose.pose.position.x = 0.01 * k
    return m


def write_bag(folder, n=200, **options):
    w = BagWriter(folder, **options)
    w.add_topic("/odom", "nav_msgs/msg/Odometry", [OFFER])
    w.add_topic("/joint_states", "sensor_msgs/JointState", [])
    for k in range(n):
        w.write("/odom", serialize_message(odom(k)), 1_000 + 2 * k * 1_000_000, 77 + k, sequence=k)
        if k % 2 == 0:
            w.write("/joint_states", serialize_message(JointState(position=[float(k)])),
                    1_000 + (2 * k + 1) * 1_000_000, 5)
    w.close()
    return w


def test_layout_and_records(tmp_path):
    folder = tmp_path / "run"
    write_bag(folder)
    assert sorted(p.name for p in folder.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    with open(folder / "run_0.mcap", "rb") as f:
        r = make_reader(f)
        assert r.get_header().profile == "ros2"
        summary = r.get_summary()
        assert summary.statistics.message_count == 300
        assert {s.name for s in summary.schemas.values()} == {"nav_msgs/msg/Odometry",
                                                              "sensor_msgs/msg/JointState"}
        for s in summary.schemas.values():
            assert s.encoding == "ros2msg"
            assert s.data.decode() == schemas.message_definition(s.name)
        by_topic = {c.topic: c for c in summary.channels.values()}
        assert by_topic["/odom"].message_encoding == "cdr"
        assert qos_yaml.load_profiles(by_topic["/odom"].metadata["offered_qos_profiles"]) == [OFFER]
        assert by_topic["/odom"].metadata["topic_type_hash"] == schemas.type_hash("nav_msgs/msg/Odometry")
        messages = [(c.topic, m) for _, c, m in r.iter_messages(log_time_order=True)]
        # rosbag2's reader needs the "rosbag2" metadata record to know the QoS format version
        meta = list(r.iter_metadata())
        assert meta and meta[0].name == "rosbag2"
        assert yaml.safe_load(meta[0].metadata["serialized_metadata"])["version"] == 9
    odoms = [m for t, m in messages if t == "/odom"]
    assert [deserialize_message(m.data, Odometry).pose.pose.position.x for m in odoms] == \
        [0.01 * k for k in range(200)]
    assert [m.publish_time for m in odoms] == [77 + k for k in range(200)]
    assert [m.sequence for m in odoms] == list(range(200))
    log_times = [m.log_time for _, m in messages]
    assert log_times == sorted(log_times)


def test_metadata_yaml_has_every_key(tmp_path):
    folder = tmp_path / "run"
    write_bag(folder)
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(info) == ["version", "storage_identifier", "duration", "starting_time",
                          "message_count", "topics_with_message_count", "compression_format",
                          "compression_mode", "relative_file_paths", "files", "custom_data",
                          "ros_distro"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["starting_time"]["nanoseconds_since_epoch"] == 1_000
    assert info["duration"]["nanoseconds"] == (2 * 199) * 1_000_000
    assert info["message_count"] == 300
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert topics["/odom"]["message_count"] == 200 and topics["/joint_states"]["message_count"] == 100
    meta = topics["/odom"]["topic_metadata"]
    assert list(meta) == ["name", "type", "serialization_format", "offered_qos_profiles",
                          "type_description_hash"]
    assert meta["type"] == "nav_msgs/msg/Odometry" and meta["serialization_format"] == "cdr"
    assert meta["offered_qos_profiles"] == [OFFER]
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", meta["type_description_hash"])
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["files"][0]["message_count"] == 300
    assert list(info["files"][0]) == ["path", "starting_time", "duration", "message_count"]


def test_split_by_size_and_duration(tmp_path):
    write_bag(tmp_path / "bysize", n=400, chunk_size=4096, max_bag_size=40_000)
    files = reader.bag_files(tmp_path / "bysize")
    assert len(files) > 3
    assert sum(1 for _ in reader.iter_messages(tmp_path / "bysize")) == 600
    times = [m.log_time_ns for m in reader.iter_messages(tmp_path / "bysize")]
    assert times == sorted(times)
    write_bag(tmp_path / "bytime", n=400, max_bag_duration=0.1)  # 0.8 s of log time
    info = yaml.safe_load((tmp_path / "bytime" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(info["relative_file_paths"]) == 8
    assert all(f["duration"]["nanoseconds"] < 100_000_000 for f in info["files"])
    assert sum(f["message_count"] for f in info["files"]) == info["message_count"] == 600


def test_lz4_compression_round_trip(tmp_path):
    write_bag(tmp_path / "z", compression="lz4", chunk_size=8192)
    with open(tmp_path / "z" / "z_0.mcap", "rb") as f:
        assert {c.compression for c in make_reader(f).get_summary().chunk_indexes} == {"lz4"}
    assert sum(1 for _ in reader.iter_messages(tmp_path / "z")) == 300


def test_bad_options_are_refused(tmp_path):
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "a", compression="gzip")
    with pytest.raises(ValueError, match="chunk_size"):
        BagWriter(tmp_path / "b", chunk_size=10)
    with pytest.raises(ValueError, match="max_chunk_interval"):
        BagWriter(tmp_path / "c", max_chunk_interval=0)
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "x").write_text("")
    with pytest.raises(ValueError, match="already exists"):
        BagWriter(tmp_path / "d")


def test_chunk_is_flushed_by_size_and_by_time(tmp_path, monkeypatch):
    import car_bag.writer as writer_module
    now = [0.0]
    monkeypatch.setattr(writer_module.time, "monotonic", lambda: now[0])
    w = BagWriter(tmp_path / "t", chunk_size=1 << 20, max_chunk_interval=0.5)
    w.add_topic("/odom", "nav_msgs/msg/Odometry")
    path = tmp_path / "t" / "t_0.mcap"
    data = serialize_message(odom(1))
    w.write("/odom", data, 1)
    size = path.stat().st_size
    now[0] = 0.4
    assert not w.flush_if_due()
    assert path.stat().st_size == size, "nothing written before the interval"
    now[0] = 0.6
    assert w.flush_if_due()
    assert path.stat().st_size > size + len(data), "the chunk is on disk after the interval"
    size = path.stat().st_size
    w.chunk_size = 4 * len(data)
    for k in range(4):
        w.write("/odom", data, 2 + k)
    assert path.stat().st_size > size + 3 * len(data), "the chunk is on disk once it is full"
    w.close()
