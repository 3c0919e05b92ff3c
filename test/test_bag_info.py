"""car bag info agrees with the MCAP reader and with metadata.yaml."""
from __future__ import annotations

import argparse

import pytest
import yaml

pytest.importorskip("rclpy")
from mcap.reader import make_reader  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from car_bag.cli import add_arguments, run  # noqa: E402
from car_bag.info import bag_info  # noqa: E402
from car_bag.writer import BagWriter  # noqa: E402


@pytest.fixture
def split_bag(tmp_path):
    folder = tmp_path / "run"
    w = BagWriter(folder, chunk_size=4096, max_bag_size=30_000)
    w.add_topic("/odom", "nav_msgs/msg/Odometry")
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for k in range(250):
        w.write("/odom", serialize_message(Odometry()), 5_000 + k * 1000)
        if k % 5 == 0:
            w.write("/clock", serialize_message(Clock()), 5_000 + k * 1000 + 1)
    w.close()
    return folder


def test_info_agrees_with_mcap_reader_and_metadata(split_bag):
    info = bag_info(split_bag)
    counts: dict[str, int] = {}
    times = []
    for f in sorted(split_bag.glob("*.mcap")):
        with open(f, "rb") as stream:
            for _, channel, message in make_reader(stream).iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                times.append(message.log_time)
    assert len(info.files) > 1
    assert {t: s.message_count for t, s in info.topics.items()} == counts == {"/odom": 250, "/clock": 50}
    assert info.start_ns == min(times) == 5_000 and info.end_ns == max(times)
    assert info.duration_ns == max(times) - min(times)
    assert info.topics["/odom"].type == "nav_msgs/msg/Odometry"
    assert info.topics["/clock"].encoding == "cdr"
    meta = yaml.safe_load((split_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == info.message_count
    assert meta["duration"]["nanoseconds"] == info.duration_ns
    assert meta["starting_time"]["nanoseconds_since_epoch"] == info.start_ns
    assert [f.path for f in info.files] == meta["relative_file_paths"]


def test_cli_prints_topics(split_bag, capsys):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert run(parser.parse_args(["info", str(split_bag)])) == 0
    out = capsys.readouterr().out
    assert "/odom" in out and "count: 250" in out and "nav_msgs/msg/Odometry" in out
    assert "Duration:" in out and "Start:" in out and "End:" in out


def test_single_mcap_file_and_missing_bag(split_bag, tmp_path):
    info = bag_info(split_bag / "run_0.mcap")
    assert len(info.files) == 1 and info.message_count > 0
    with pytest.raises(ValueError):
        bag_info(tmp_path / "nothing")
