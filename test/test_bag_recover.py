"""car bag recover: a file cut anywhere keeps every message of every complete chunk."""
from __future__ import annotations

import shutil

import pytest
import yaml

pytest.importorskip("rclpy")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st
from mcap.reader import make_reader  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from car_bag import reader, recover  # noqa: E402
from car_bag.cli import add_arguments, run  # noqa: E402
from car_bag.writer import BagWriter  # noqa: E402

N = 300


@pytest.fixture(scope="module")
def complete_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp("src") / "run"
    w = BagWriter(folder, chunk_size=8 * 1024)
    w.add_topic("/odom", "nav_msgs/msg/Odometry")
    for k in range(N):
        m = Odometry()
        m.pose.pose.position.x = float(k)
        w.write("/odom", serialize_message(m), 1_000_000 * (k + 1), k)
    w.close()
    path = folder / "run_0.mcap"
    with open(path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    # messages of log time t are in chunk c iff start <= t <= end (times are unique)
    ends = [(c.chunk_start_offset + c.chunk_length, c.message_end_time) for c in chunks]
    return path, ends


def expected_after_cut(ends, cut: int) -> int:
    """Messages in the chunks whose record ends at or before byte ``cut``."""
    last = max((t for end, t in ends if end <= cut), default=0)
    return last // 1_000_000


def cut_copy(src, tmp_path, cut: int):
    folder = tmp_path / "crash"
    folder.mkdir()
    dst = folder / "crash_0.mcap"
    dst.write_bytes(src.read_bytes()[:cut])
    return folder, dst


@settings(max_examples=15, deadline=None)
@given(fraction=st.floats(0.02, 0.999))
def test_cut_anywhere_keeps_complete_chunks(complete_bag, tmp_path_factory, fraction):
    src, ends = complete_bag
    cut = int(src.stat().st_size * fraction)
    folder, dst = cut_copy(src, tmp_path_factory.mktemp("cut"), cut)
    [result] = recover.recover_bag(folder)
    expected = expected_after_cut(ends, cut)
    assert result.recovered and result.messages == expected
    got = [deserialize_message(m.data, Odometry).pose.pose.position.x
           for m in reader.iter_messages(folder)]
    assert got == [float(k) for k in range(expected)]
    assert (folder / "crash_0.mcap.truncated").stat().st_size == cut
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == expected
    assert info["topics_with_message_count"][0]["topic_metadata"]["type"] == "nav_msgs/msg/Odometry"
    with open(dst, "rb") as f:
        summary = make_reader(f).get_summary()
        assert summary.statistics.message_count == expected
        assert [m.name for m in make_reader(f).iter_metadata()] == ["rosbag2"]


def test_complete_file_is_left_alone_and_cli_reports(complete_bag, tmp_path, capsys):
    src, _ = complete_bag
    folder = tmp_path / "ok"
    folder.mkdir()
    shutil.copy(src, folder / "ok_0.mcap")
    before = (folder / "ok_0.mcap").read_bytes()
    import argparse
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert run(parser.parse_args(["recover", str(folder)])) == 0
    assert "nothing to recover" in capsys.readouterr().out
    assert (folder / "ok_0.mcap").read_bytes() == before
    assert (folder / "metadata.yaml").is_file()


def test_cut_inside_the_header_area_is_refused_and_left_alone(complete_bag, tmp_path):
    # 40 bytes: the magic and part of the Header record, nothing valid to recover
    src, _ = complete_bag
    folder, dst = cut_copy(src, tmp_path, 40)
    with pytest.raises(reader.BagError, match="no whole MCAP header.*nothing to recover"):
        recover.recover_bag(folder)
    assert dst.read_bytes() == src.read_bytes()[:40]
    assert sorted(p.name for p in folder.iterdir()) == ["crash_0.mcap"]


def test_cut_after_the_channels_gives_an_empty_bag(complete_bag, tmp_path):
    src, ends = complete_bag
    with open(src, "rb") as f:
        first_chunk = min(c.chunk_start_offset for c in make_reader(f).get_summary().chunk_indexes)
    folder, _ = cut_copy(src, tmp_path, first_chunk)
    [result] = recover.recover_bag(folder)
    assert result.messages == 0
    assert list(reader.iter_messages(folder)) == []
    assert reader.topics(folder) == {}  # the channels ride in the first chunk
