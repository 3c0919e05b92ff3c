"""The recorder node, end to end over ROS: a 1 kHz round trip with zero loss, topic selection,
SIGKILL then recover. (The golden-bag controller regression is in test_bag_golden.py.)"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
from rclpy.serialization import deserialize_message  # noqa: E402

import bag_publisher  # noqa: E402
from car_bag import reader, recover, schemas  # noqa: E402
from car_bag.info import bag_info  # noqa: E402
from car_tools.cli import SUBCOMMANDS  # noqa: E402
from car_tools.processes import wait_until  # noqa: E402
from ros2msg_decoder import decode, message_to_dict  # noqa: E402

HERE = Path(__file__).resolve().parent
PUBLISHER = [sys.executable, str(HERE / "bag_publisher.py")]
STREAM_TOPICS = {"/odom": "odom", "/joint_states": "joint_states", "/drive_cmd": "drive_cmd"}


def start_recorder(processes, output: Path, *params: str, name: str = "recorder"):
    args = ["-p", f"output:={output}"]
    for p in params:
        args += ["-p", p]
    return processes.start_node("recorder", args, name=name)


def run_publisher(processes, tmp_path, *args: str, timeout: float = 60.0) -> dict:
    out = tmp_path / "published.json"
    proc = processes.start("publisher", [*PUBLISHER, "--out", str(out), *args])
    assert proc.wait(timeout) == 0, "publisher failed"
    return json.loads(out.read_text())


def by_topic(bag) -> dict[str, list]:
    out: dict[str, list] = {}
    for message in reader.iter_messages(bag):
        out.setdefault(message.topic, []).append(message)
    return out


def test_round_trip_1khz_sim_time_zero_loss(processes, tmp_path):
    bag = tmp_path / "run"
    start_recorder(processes, bag, "use_sim_time:=true")
    rate, count = 1000.0, 3000
    # /clock: the recorder's sim-time clock subscribes before its recording subscription does; wait for both.
    summary = run_publisher(processes, tmp_path, "--rate", str(rate), "--count", str(count),
                            "--clock", "--latched", "--wait", "odom=1", "--wait", "joint_states=1",
                            "--wait", "drive_cmd=1", "--wait", "/clock=2")
    assert processes.stop("recorder") == 0, "recorder must exit cleanly on SIGINT"
    assert (bag / "metadata.yaml").is_file() and (bag / "run_0.mcap").is_file()
    messages = by_topic(bag)
    # zero loss on odom, joint_states, drive_cmd and /clock at 1 kHz
    for topic in ["/odom", "/joint_states", "/drive_cmd", "/clock"]:
        counted = summary["counts"][topic.lstrip("/") if topic != "/clock" else "/clock"]
        assert len(messages[topic]) == count == counted, topic
    # latched topics published before the recorder subscribed still arrive (TRANSIENT_LOCAL)
    assert len(messages["/reference_path"]) == 1 and len(messages["/goal_pose"]) == 1
    # content equal to what was published, in order
    for topic, relative in STREAM_TOPICS.items():
        for k, message in enumerate(messages[topic]):
            expected = bag_publisher.make_messages(k, rate)[relative]
            got = deserialize_message(message.data, type(expected))
            assert got == expected, (topic, k)
    # log time = node clock = sim time (the latest /clock), publish time = source (wall) time
    first_tick, last_tick = bag_publisher.tick_ns(0, rate), bag_publisher.tick_ns(count - 1, rate)
    odom_log = [m.log_time_ns for m in messages["/odom"]]
    assert odom_log == sorted(odom_log)
    assert all(first_tick - 10_000_000 <= t <= last_tick for t in odom_log[5:])
    wall_now = time.time_ns()
    assert all(wall_now - 120e9 < m.publish_time_ns < wall_now for m in messages["/odom"])
    # types, encodings and QoS as offered
    topics = reader.topics(bag)
    assert topics["/odom"].type == "nav_msgs/msg/Odometry" and topics["/odom"].encoding == "cdr"
    assert topics["/reference_path"].offered_qos_profiles[0]["durability"] == "transient_local"
    assert topics["/odom"].offered_qos_profiles[0]["reliability"] == "reliable"
    assert topics["/odom"].type_hash == schemas.type_hash("nav_msgs/msg/Odometry")
    # bag info agrees with the reader
    info = bag_info(bag)
    assert {t: s.message_count for t, s in info.topics.items()} == {t: len(m) for t, m in messages.items()}
    all_log = [m.log_time_ns for ms in messages.values() for m in ms]
    assert info.start_ns == min(all_log) and info.end_ns == max(all_log)
    # the stored schemas decode the stored bytes with an independent decoder
    from mcap.reader import make_reader
    with open(bag / "run_0.mcap", "rb") as f:
        for i, (schema, channel, message) in enumerate(make_reader(f).iter_messages()):
            if channel.topic == "/rosout" or i % 97:
                continue
            cls = schemas.message_class(schema.name)
            assert decode(schema.name, schema.data.decode(), message.data) == \
                message_to_dict(deserialize_message(message.data, cls))


def test_topic_selection(processes, tmp_path):
    only = tmp_path / "only"
    regex = tmp_path / "regex"
    start_recorder(processes, only, "topics:=[odom, /goal_pose]", name="rec_list")
    start_recorder(processes, regex, "regex:=/(joint_states|drive_cmd|reference_path)",
                   "exclude:=/drive.*", name="rec_regex")
    # drive_cmd is selected by neither recorder: wait for the two streams that are selected, each by one
    run_publisher(processes, tmp_path, "--rate", "100", "--count", "50", "--latched",
                  "--wait", "odom=1", "--wait", "joint_states=1")
    processes.stop("rec_list")
    processes.stop("rec_regex")
    assert set(reader.topics(only)) == {"/odom", "/goal_pose"}
    assert set(reader.topics(regex)) == {"/joint_states", "/reference_path"}
    assert reader.topics(only)["/odom"].message_count == 50


def test_bad_parameter_is_refused(processes, tmp_path):
    proc = start_recorder(processes, tmp_path / "x", "compression:=gzip")
    assert proc.wait(20) == 2


def run_in(cwd: Path, env: dict, cmd: list[str], timeout: float = 60.0) -> subprocess.CompletedProcess:
    """Run ``cmd`` in ``cwd``; a command that does not end is killed (subprocess.run's timeout)."""
    return subprocess.run(cmd, cwd=cwd, env=env, stdin=subprocess.DEVNULL, capture_output=True,
                          text=True, timeout=timeout)


RECORDER = [sys.executable, "-m", "car_bag.recorder_node"]


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_prints_help_and_records_nothing(flag, ros_env, tmp_path):
    # it used to start recording into ./rosbag2_<date>/ and never exit
    done = run_in(tmp_path, ros_env, [*RECORDER, flag], timeout=30)
    assert done.returncode == 0, done.stderr
    assert "Parameters" in done.stdout and "compression" in done.stdout and "output" in done.stdout
    assert list(tmp_path.iterdir()) == [], "no bag folder"


def _output_under_a_file(tmp: Path) -> list[str]:
    (tmp / "a_file").write_text("x")
    return ["-p", f"output:={tmp / 'a_file' / 'bag'}"]


BAD_PARAMETERS = {
    "compression": ["-p", "compression:=bogus"],
    "output": None,  # under a regular file: cannot be created
    "topics": ["-p", "topics:=[]"],
    "topics ": ["-p", "topics:=['']"],
    "topics  ": ["-p", "topics:=odom"],
    "topics   ": ["-p", "topics:=['bad name!']"],
    "chunk_size": ["-p", "chunk_size:=10"],
    "qos_depth": ["-p", "qos_depth:=1.5"],
    "max_bag_duration": ["-p", "max_bag_duration:=.nan"],
    "max_chunk_interval": ["-p", "max_chunk_interval:=0.0"],
    "regex": ["-p", "regex:=("],
}


@pytest.mark.parametrize("name", list(BAD_PARAMETERS))
def test_bad_parameters_are_refused_before_any_folder(name, ros_env, tmp_path):
    args = BAD_PARAMETERS[name] or _output_under_a_file(tmp_path)
    if name != "output":
        args = [*args, "-p", f"output:={tmp_path / 'bag'}"]
    before = set(tmp_path.iterdir())
    done = run_in(tmp_path, ros_env, [*RECORDER, "--ros-args", *args], timeout=30)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert f"'{name.strip()}'" in lines[0], lines[0]
    assert set(tmp_path.iterdir()) == before, "no folder is created"


def test_bad_parameter_default_output_creates_nothing(ros_env, tmp_path):
    done = run_in(tmp_path, ros_env, [*RECORDER, "--ros-args", "-p", "compression:=bogus"], timeout=30)
    assert done.returncode == 2 and "none, lz4, zstd" in done.stderr
    assert list(tmp_path.iterdir()) == [], "no ./rosbag2_<date>/ left behind"


EXECUTABLES = {
    "simulator": [sys.executable, "-m", "car_sim.nodes.simulator_node"],
    "planner": [sys.executable, "-m", "car_control.nodes.planner_node"],
    "controller": [sys.executable, "-m", "car_control.nodes.controller_node"],
    "recorder": RECORDER,
    "car": [sys.executable, "-m", "car_tools.cli"],
}
CAR_SUBCOMMANDS = [*SUBCOMMANDS, "bag info", "bag export", "bag recover"]  # every `car` subcommand


@pytest.mark.slow
def test_every_help_starts_nothing(ros_env, tmp_path):
    commands = [cmd for cmd in EXECUTABLES.values()]
    commands += [[*EXECUTABLES["car"], *sub.split()] for sub in CAR_SUBCOMMANDS]
    for cmd in commands:
        done = run_in(tmp_path, ros_env, [*cmd, "--help"], timeout=60)
        assert done.returncode == 0, (cmd, done.stderr)
        assert len(done.stdout.splitlines()) > 3, cmd
        assert list(tmp_path.iterdir()) == [], (cmd, list(tmp_path.iterdir()))


def messages_on_disk(data: bytes) -> list[tuple[str, int, int, int, bytes]]:
    """``(topic, log_time, publish_time, sequence, data)`` of every message in a whole,
    CRC-valid, uncompressed chunk of raw MCAP bytes, read with struct only (independent of the
    mcap package and of car_bag): what reached the disk in complete chunks."""
    import struct
    import zlib

    def string(buf: bytes, o: int) -> tuple[str, int]:
        (n,) = struct.unpack_from("<I", buf, o)
        return buf[o + 4:o + 4 + n].decode(), o + 4 + n

    topics: dict[int, str] = {}
    out = []

    def records(buf: bytes, o: int, end: int):
        while o + 9 <= end:
            opcode, length = struct.unpack_from("<BQ", buf, o)
            if o + 9 + length > end:
                return
            yield opcode, buf[o + 9:o + 9 + length]
            o += 9 + length

    def visit(opcode: int, body: bytes) -> None:
        if opcode == 0x04:  # Channel
            cid, _schema = struct.unpack_from("<HH", body, 0)
            topics[cid], _ = string(body, 4)
        elif opcode == 0x05:  # Message
            cid, seq, log_time, pub_time = struct.unpack_from("<HIQQ", body, 0)
            out.append((topics[cid], log_time, pub_time, seq, body[22:]))

    assert data[:8] == b"\x89MCAP0\r\n"
    for opcode, body in records(data, 8, len(data)):
        if opcode == 0x06:  # Chunk
            _start, _end, size, crc = struct.unpack_from("<QQQI", body, 0)
            compression, o = string(body, 28)
            (n,) = struct.unpack_from("<Q", body, o)
            inner = body[o + 8:o + 8 + n]
            assert compression == "" and len(inner) == size
            if crc and zlib.crc32(inner) != crc:
                continue
            for inner_opcode, inner_body in records(inner, 0, len(inner)):
                visit(inner_opcode, inner_body)
        else:
            visit(opcode, body)
    return out


def test_sigkill_then_recover(processes, tmp_path, capsys):
    bag = tmp_path / "killed"
    chunk_interval = 0.2
    start_recorder(processes, bag, "chunk_size:=65536", f"max_chunk_interval:={chunk_interval}")
    rate, count = 500.0, 2000
    out = tmp_path / "published.json"
    publisher = processes.start("publisher", [*PUBLISHER, "--out", str(out), "--rate", str(rate),
                                              "--count", str(count), "--latched"])
    mcap_file = bag / "killed_0.mcap"
    assert wait_until(lambda: mcap_file.is_file() and mcap_file.stat().st_size > 300_000, 30)
    time.sleep(0.5)
    recorder = processes.procs[0][1]
    kill_ns = time.time_ns()
    os.killpg(recorder.pid, signal.SIGKILL)
    recorder.wait(5)
    on_disk = mcap_file.read_bytes()  # what the recorder had written when it died
    assert publisher.wait(60) == 0
    assert not (bag / "metadata.yaml").exists(), "a killed recorder cannot have closed the bag"
    # before recovery: one line naming the problem and car bag recover, exit 2, no traceback
    for action in (["bag", "info"], ["bag", "export"], ["play"]):
        extra = ["--csv", "--out", str(tmp_path / "csv")] if action[-1] == "export" else []
        done = subprocess.run([sys.executable, "-m", "car_tools.cli", *action, str(bag), *extra],
                              env=processes.env, capture_output=True, text=True, timeout=60)
        assert done.returncode == 2, (action, done.stderr)
        assert len(done.stderr.strip().splitlines()) == 1 and "car bag recover" in done.stderr, done.stderr
        assert "killed_0.mcap" in done.stderr and "Traceback" not in done.stderr
    results = recover.recover_bag(bag)
    note = results[0].note()
    # every message that reached the disk in a complete chunk is in the recovered bag, no other
    recovered = [(m.topic, m.log_time_ns, m.publish_time_ns, m.sequence, m.data)
                 for m in reader.iter_messages(bag)]
    expected = messages_on_disk(on_disk)
    assert sorted(recovered) == sorted(expected) and len(recovered) == results[0].messages
    messages = by_topic(bag)
    losses = {}
    for topic, relative in STREAM_TOPICS.items():
        got = messages[topic]
        # a contiguous prefix, equal to what was published
        for k, message in enumerate(got):
            expected_msg = bag_publisher.make_messages(k, rate)[relative]
            assert deserialize_message(message.data, type(expected_msg)) == expected_msg
        first_pub = got[0].publish_time_ns
        published_before_kill = int((kill_ns - first_pub) * 1e-9 * rate) + 1
        losses[topic] = published_before_kill - len(got)
        # what is lost is the chunk in progress (bounded by max_chunk_interval: test_bag_writer);
        # printed, not asserted: on a loaded machine the wall-clock gap has no bound
    assert len(messages["/reference_path"]) == 1
    assert bag_info(bag).message_count == sum(len(m) for m in messages.values())
    with capsys.disabled():
        print(f"\nSIGKILL+recover: {note}\n  estimated messages lost per topic (published before the "
              f"kill but not in a complete chunk): {losses}")


def test_sigterm_closes_the_bag(processes, tmp_path):
    bag = tmp_path / "term"
    proc = start_recorder(processes, bag, "max_bag_duration:=0.0", "compression:=lz4")
    assert wait_until(lambda: (bag / "term_0.mcap").is_file(), 20)
    time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGTERM)
    assert proc.wait(10) == 0
    assert (bag / "metadata.yaml").is_file()
    assert recover.is_complete(bag / "term_0.mcap")


def test_sigint_closes_the_bag_while_publishers_go_on(processes, tmp_path):
    """The recorder drained until 0.3 s without a message: beside a live 1 kHz simulator (or a
    second run on the domain) it never closed its bag and had to be killed."""
    processes.start_node("simulator", ["-p", "mode:=realtime", "-p", "control_period:=0.001"])
    bag = tmp_path / "live"
    proc = start_recorder(processes, bag, "topics:=[\"odom\", \"joint_states\", \"/clock\"]")
    assert wait_until(lambda: (bag / "live_0.mcap").is_file() and (bag / "live_0.mcap").stat().st_size > 20_000, 30)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        code = proc.wait(30)   # only stops a hung test: the drain is bounded (2 s) by the recorder
    except subprocess.TimeoutExpired:
        pytest.fail("the recorder did not close its bag while the simulator kept publishing")
    assert code == 0 and recover.is_complete(bag / "live_0.mcap")
    assert bag_info(bag).message_count > 0
