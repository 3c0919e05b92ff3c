"""Damaged bags: ``car bag info|export``, ``car play`` and ``car bag recover`` on empty, garbage,
cut, bit-flipped files and on folders whose metadata.yaml is missing or broken give one line
naming the file and the problem (and ``car bag recover``), a non-zero exit code, never a raw
mcap exception or a traceback. Recover refuses what holds nothing valid and leaves it untouched."""
from __future__ import annotations

import random
import shutil
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st
from mcap.reader import make_reader  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from car_bag import reader, recover  # noqa: E402
from car_bag.export import export_csv  # noqa: E402
from car_bag.info import bag_info  # noqa: E402
from car_bag.writer import BagWriter  # noqa: E402
from car_tools import cli  # noqa: E402

N = 200


def write_bag(folder: Path, n: int = N) -> Path:
    w = BagWriter(folder, chunk_size=4 * 1024)
    w.add_topic("/odom", "nav_msgs/msg/Odometry")
    for k in range(n):
        m = Odometry()
        m.header.stamp.nanosec = k
        m.pose.pose.position.x = float(k)
        w.write("/odom", serialize_message(m), 1_000_000 * (k + 1), k)
    w.close()
    return folder / f"{folder.name}_0.mcap"


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    return write_bag(tmp_path_factory.mktemp("good") / "good")


def chunk_offsets(path: Path) -> list[tuple[int, int]]:
    with open(path, "rb") as f:
        return sorted((c.chunk_start_offset, c.chunk_length) for c in make_reader(f).get_summary().chunk_indexes)


def make_damaged(kind: str, good: Path, tmp: Path) -> tuple[Path, str]:
    """A damaged bag of ``kind`` under ``tmp``; returns it and a word its error must name."""
    data = good.read_bytes()
    if kind in ("empty", "garbage", "text", "cut_half", "no_footer", "magic_only", "chunk_flip"):
        path = tmp / f"{kind}.mcap"
        content = {
            "empty": b"",
            "garbage": random.Random(1).randbytes(5000),
            "text": b"hello, not a bag\n",
            "cut_half": data[:len(data) // 2],
            "no_footer": data[:-100],
            "magic_only": data[:8],
        }.get(kind)
        if kind == "chunk_flip":
            start, length = chunk_offsets(good)[2]
            flipped = bytearray(data)
            flipped[start + length - 10] ^= 0x55  # inside the chunk's records: CRC mismatch
            content = bytes(flipped)
        path.write_bytes(content)
        return path, path.name
    folder = tmp / kind
    shutil.copytree(good.parent, folder)
    mcap = folder / good.name
    if kind == "killed":  # what a SIGKILLed recorder leaves: cut file, no metadata.yaml
        (folder / "metadata.yaml").unlink()
        mcap.write_bytes(data[:len(data) * 2 // 3])
        return folder, "no footer"
    if kind == "no_metadata":
        (folder / "metadata.yaml").unlink()
        return folder, "metadata.yaml"
    if kind == "bad_yaml":
        (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: [\n")
        return folder, "metadata.yaml"
    if kind == "not_mapping":
        (folder / "metadata.yaml").write_text("- just\n- a list\n")
        return folder, "metadata.yaml"
    if kind == "lists_missing_file":
        text = (folder / "metadata.yaml").read_text().replace(good.name, "gone_7.mcap")
        (folder / "metadata.yaml").write_text(text)
        return folder, "gone_7.mcap"
    raise AssertionError(kind)


SUMMARY_DAMAGE = ["empty", "garbage", "text", "cut_half", "no_footer", "magic_only", "killed",
                  "no_metadata", "bad_yaml", "not_mapping", "lists_missing_file"]


def run_car(argv: list[str], capsys) -> tuple[int, str, str]:
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_one_line_error(code: int, err: str, name: str) -> None:
    assert code != 0
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert name in lines[0], err
    assert "car bag recover" in lines[0], err


@pytest.mark.parametrize("kind", SUMMARY_DAMAGE)
def test_info_export_play_give_one_line(kind, good, tmp_path, capsys):
    bag, name = make_damaged(kind, good, tmp_path)
    code, _, err = run_car(["bag", "info", str(bag)], capsys)
    assert_one_line_error(code, err, name)
    out = tmp_path / "csv"
    code, _, err = run_car(["bag", "export", str(bag), "--csv", "--out", str(out)], capsys)
    assert_one_line_error(code, err, name)
    assert not out.exists(), "nothing is written for a damaged bag"
    code, _, err = run_car(["play", str(bag), "--delay", "0"], capsys)
    assert_one_line_error(code, err, name)


def test_flipped_chunk_is_named_by_export_and_play(good, tmp_path, capsys):
    bag, name = make_damaged("chunk_flip", good, tmp_path)
    # info reads the summary only (intact): it still answers
    assert bag_info(bag).message_count == N
    out = tmp_path / "csv"
    code, _, err = run_car(["bag", "export", str(bag), "--csv", "--out", str(out)], capsys)
    assert_one_line_error(code, err, name)
    assert "damaged chunk" in err
    assert not list(out.glob("*.csv")), "the partial CSVs are removed"
    with pytest.raises(reader.BagError, match="damaged chunk"):
        list(reader.iter_messages(bag))
    # play meets the damaged chunk after ROS has started: still one line, exit 2
    code, _, err = run_car(["play", str(bag), "--delay", "0", "--rate", "1000"], capsys)
    assert_one_line_error(code, err, name)


def test_recover_refuses_what_holds_nothing_valid(good, tmp_path, capsys):
    for kind in ("empty", "garbage", "text", "magic_only"):
        bag, name = make_damaged(kind, good, tmp_path)
        before = bag.read_bytes()
        code, out, err = run_car(["bag", "recover", str(bag)], capsys)
        assert code != 0 and "Traceback" not in err and len(err.strip().splitlines()) == 1, (kind, err)
        assert name in err and "nothing to recover" in err, err
        assert "recovered" not in out
        assert bag.read_bytes() == before, "left untouched"
        assert not bag.with_name(bag.name + ".truncated").exists()
        assert not bag.with_name(bag.name + ".recovering").exists()


def test_recover_refuses_a_folder_holding_a_garbage_file(good, tmp_path, capsys):
    folder, _ = make_damaged("killed", good, tmp_path)
    (folder / "good_1.mcap").write_bytes(b"garbage" * 100)
    before = (folder / "good_0.mcap").read_bytes()
    code, _, err = run_car(["bag", "recover", str(folder)], capsys)
    assert code != 0 and "good_1.mcap" in err and len(err.strip().splitlines()) == 1
    assert (folder / "good_0.mcap").read_bytes() == before


@pytest.mark.parametrize("kind", ["killed", "no_metadata", "bad_yaml", "not_mapping",
                                  "lists_missing_file", "cut_half", "no_footer"])
def test_recover_then_the_bag_reads(kind, good, tmp_path, capsys):
    bag, _ = make_damaged(kind, good, tmp_path)
    code, out, err = run_car(["bag", "recover", str(bag)], capsys)
    assert code == 0, err
    xs = [deserialize_message(m.data, Odometry).pose.pose.position.x for m in reader.iter_messages(bag)]
    assert xs == [float(k) for k in range(len(xs))], "a contiguous prefix"
    if kind in ("no_metadata", "bad_yaml", "not_mapping", "lists_missing_file", "no_footer"):
        assert len(xs) == N, "every message of a whole data section is kept"
    assert bag_info(bag).message_count == len(xs)
    code, _, err = run_car(["bag", "info", str(bag)], capsys)
    assert code == 0, err


def test_recover_skips_a_flipped_chunk_and_keeps_the_rest(good, tmp_path):
    bag, _ = make_damaged("chunk_flip", good, tmp_path)
    [result] = recover.recover_bag(bag)
    assert result.recovered and result.skipped_chunks == 1
    xs = [deserialize_message(m.data, Odometry).pose.pose.position.x for m in reader.iter_messages(bag)]
    assert len(xs) == result.messages and 0 < N - len(xs) < N // 4, "only the flipped chunk is lost"
    assert xs == sorted(xs) and xs[-1] == float(N - 1)


def test_bad_message_bytes_are_a_bag_error(tmp_path):
    folder = tmp_path / "odd"
    w = BagWriter(folder)
    w.add_topic("/odom", "nav_msgs/msg/Odometry")
    w.write("/odom", b"\x00\x01\x00\x00garbage", 1)
    w.close()
    with pytest.raises(reader.BagError, match="/odom.*not a valid nav_msgs/msg/Odometry"):
        list(reader.read_messages(folder))


# -- fuzz: every cut and every bit flip gives a whole answer or one line -------------------------

def _entry_points(bag: Path, out: Path):
    yield "info", lambda: bag_info(bag)
    yield "topics", lambda: reader.topics(bag)
    yield "read", lambda: list(reader.read_messages(bag))
    yield "export", lambda: export_csv(bag, out)


def _check_entry_points(bag: Path, out: Path) -> None:
    for name, call in _entry_points(bag, out):
        try:
            call()
        except ValueError as exc:
            text = str(exc)
            assert "\n" not in text and text, (name, text)
            assert isinstance(exc, reader.BagError) or "odom" in text, (name, type(exc), text)
        # anything else (McapError, struct.error, KeyError, RMWError...) fails the test


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0.0, 1.0), flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(1, 255)),
                                             max_size=4))
def test_fuzz_cut_and_flipped_bags(good, tmp_path_factory, cut, flips):
    data = bytearray(good.read_bytes())
    for where, mask in flips:
        data[min(len(data) - 1, int(where * len(data)))] ^= mask
    data = data[:int(cut * len(data))] if cut < 0.98 else data
    tmp = tmp_path_factory.mktemp("fuzz")
    bag = tmp / "f.mcap"
    bag.write_bytes(bytes(data))
    _check_entry_points(bag, tmp / "csv")
    try:
        recover.recover_bag(bag)
    except reader.BagError as exc:
        assert "\n" not in str(exc)
        return
    _check_entry_points(bag, tmp / "csv2")
    bag_info(bag)  # a recovered file is whole
