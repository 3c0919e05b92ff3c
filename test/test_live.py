"""``car run --live``: the run's topics over the Foxglove WebSocket protocol (car_bag/live_node.py).

A minimal client (RFC 6455 over a socket, subprotocol ``foxglove.sdk.v1``) connects during the
run, subscribes to every advertised channel (advertise -> subscribe -> binary message frames) and
decodes the odom messages' CDR with rclpy. The server and every process stop when the run ends,
failed or not. The layout in config/foxglove/ is valid JSON naming the run's topics.
"""
from __future__ import annotations

import base64
import json
import math
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYOUT = ROOT / "config" / "foxglove" / "car_run.json"


class FoxgloveClient:
    """A minimal Foxglove WebSocket client: text frames are JSON control messages, binary frames
    data (opcode 1: message data, 2: time)."""

    def __init__(self, host: str, port: int, timeout: float = 5.0):
        self.sock = socket.create_connection((host, port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                           "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n").encode())
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("closed during the handshake")
            self.buf += chunk
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        if not head.startswith(b"HTTP/1.1 101"):
            raise ConnectionError(head.decode(errors="replace"))

    def _read(self, n: int) -> bytes:
        while len(self.buf) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def _send(self, opcode: int, payload: bytes) -> None:
        mask = os.urandom(4)
        n = len(payload)
        head = bytes([0x80 | opcode])
        head += bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n)
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def send_json(self, obj) -> None:
        self._send(1, json.dumps(obj).encode())

    def recv(self) -> tuple[int, bytes]:
        """The next data message, (1 text | 2 binary, payload); answers pings."""
        message, kind = b"", 0
        while True:
            b0, b1 = self._read(2)
            opcode, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            payload = self._read(n)
            if opcode == 9:
                self._send(10, payload)
                continue
            if opcode == 8:
                raise ConnectionError("closed by the server")
            kind = opcode or kind
            message += payload
            if b0 & 0x80:
                return kind, message

    def close(self) -> None:
        try:
            self._send(8, b"")
        except OSError:
            pass
        self.sock.close()


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def connect(port: int, proc: subprocess.Popen, timeout: float = 90.0) -> FoxgloveClient:
    """Connect as soon as the server listens (the run starts it after the domain check)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return FoxgloveClient("127.0.0.1", port)
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise
            time.sleep(0.1)


#: what a viewer of the layout subscribes to (not /clock, /joint_states at 1 kHz: a slow client loses
#: the oldest messages of its queue, which could be all of a 20 Hz topic's)
VIEWED = {"/odom", "/markers", "/base_transform", "/driven_path", "/reference_trajectory", "/reference_path",
          "/goal_pose", "/drive_cmd"}


UNKNOWN_CHANNEL = re.compile(r"Unknown channel ID: (\d+)")


def watch(client: FoxgloveClient, proc: subprocess.Popen) -> dict:
    """Subscribe to the viewed channels; collect messages until the server closes."""
    channels, subscriptions, got, times = {}, {}, {}, []
    sent: dict[int, int] = {}  # subscription id -> channel id
    next_id = 1
    try:
        while True:
            try:
                kind, data = client.recv()
            except TimeoutError:
                if proc.poll() is not None:
                    break
                continue
            if kind == 1:
                msg = json.loads(data)
                unknown = UNKNOWN_CHANNEL.match(msg.get("message", "")) if msg["op"] == "status" else None
                if unknown:
                    # The SDK can answer a subscription sent right after the advertisement with
                    # "Unknown channel ID" (seen under load): ask again, as a viewer would.
                    channel_id = int(unknown.group(1))
                    again = [{"id": i, "channelId": c} for i, c in sent.items() if c == channel_id]
                    if again:
                        client.send_json({"op": "subscribe", "subscriptions": again})
                if msg["op"] != "advertise":
                    continue
                new = []
                for ch in msg["channels"]:
                    channels[ch["topic"]] = ch
                    if ch["topic"] not in VIEWED:
                        continue
                    subscriptions[next_id] = ch["topic"]
                    sent[next_id] = ch["id"]
                    new.append({"id": next_id, "channelId": ch["id"]})
                    next_id += 1
                if new:
                    client.send_json({"op": "subscribe", "subscriptions": new})
            elif data[0] == 1:
                sub_id, log_time = struct.unpack_from("<IQ", data, 1)
                got.setdefault(subscriptions[sub_id], []).append((log_time, data[13:]))
            elif data[0] == 2:
                times.append(struct.unpack_from("<Q", data, 1)[0])
    except (ConnectionError, OSError):
        pass  # the run ended: the server closed the connection
    finally:
        client.close()
    return {"channels": channels, "messages": got, "times": times}


def processes_with_marker(marker: str) -> list[int]:
    """PIDs whose environment holds ``marker`` (the run's processes inherit it)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if marker.encode() in (entry / "environ").read_bytes():
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


def live_run(tmp_path: Path, ros_env: dict, mode: str, *extra: str) -> tuple[subprocess.CompletedProcess, dict, str]:
    """``car run default --live`` with a client connected during the run; (process, what the client
    got, the marker of the run's processes)."""
    port = free_port()
    marker = uuid.uuid4().hex
    env = dict(ros_env, CAR_TEST_MARKER=marker)
    cmd = [sys.executable, "-m", "car_tools.cli", "run", "default", "--mode", mode, "--live", "--live-port", str(port),
           "--out", str(tmp_path / "run"), "--no-figures", "--quiet", *extra]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        seen = watch(connect(port, proc), proc)
        out, _ = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)   # car run stops its processes on Ctrl-C
            try:
                proc.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
    return subprocess.CompletedProcess(cmd, proc.returncode, out), dict(seen, port=port), marker


def odom_of(cdr: bytes):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    return deserialize_message(cdr, Odometry)


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_client_connected_during_the_run_gets_odom(mode, tmp_path, ros_env):
    # Lockstep runs faster than real time: 10 s of sim time leave the bridge time to find the client's
    # subscription to /odom (it waits for the bridge, not for the client, before t = 0).
    duration = 3.0 if mode == "realtime" else 10.0
    done, seen, marker = live_run(tmp_path, ros_env, mode, "--set", f"duration={duration}")
    assert done.returncode == 0, done.stdout
    odom = seen["channels"]["/odom"]
    assert (odom["encoding"], odom["schemaName"], odom["schemaEncoding"]) == ("cdr", "nav_msgs/msg/Odometry", "ros2msg")
    assert "MSG: std_msgs/Header" in odom["schema"] and "MSG: geometry_msgs/PoseWithCovariance" in odom["schema"]
    messages = seen["messages"].get("/odom", [])
    assert len(messages) >= 100, {t: len(m) for t, m in seen["messages"].items()}
    decoded = [odom_of(cdr) for _, cdr in messages]
    assert all(m.header.frame_id == "odom" and math.isfinite(m.pose.pose.position.x) for m in decoded)
    # Log times are sim time, and the sim time is broadcast: within the run's duration, not wall-clock time.
    assert all(0 <= t <= (duration + 0.5) * 1e9 for t, _ in messages)
    assert seen["times"] and max(seen["times"]) > 0.5e9
    # The latched reference reaches a client that connected after it was published.
    assert seen["messages"].get("/reference_trajectory")
    # Markers, once a node publishes them: every advertised MarkerArray channel delivers.
    for topic, ch in seen["channels"].items():
        if ch["schemaName"] == "visualization_msgs/msg/MarkerArray":
            assert seen["messages"].get(topic), f"no message on {topic}"
            from rclpy.serialization import deserialize_message
            from visualization_msgs.msg import MarkerArray

            markers = deserialize_message(seen["messages"][topic][-1][1], MarkerArray)
            assert markers.markers and all(m.header.frame_id == "odom" for m in markers.markers)
    # Everything stopped with the run: no process left, the port free again.
    time.sleep(0.5)
    assert processes_with_marker(marker) == []
    from car_bag.live_node import port_problem

    assert port_problem("127.0.0.1", seen["port"]) == ""
    assert "live: stopped the server" in (tmp_path / "run" / "logs" / "live.log").read_text()


@pytest.mark.ros
@pytest.mark.slow
def test_a_failed_run_stops_the_server_too(tmp_path, ros_env):
    # A timeout ends the run as a failure (run.complete false, exit code 1) while the client watches.
    # 15 s: the client connects and the simulator starts (after five nodes have booted) well before it.
    done, seen, marker = live_run(tmp_path, ros_env, "realtime", "--set", "duration=60", "--timeout", "15")
    assert done.returncode == 1, done.stdout
    assert "did not finish" in done.stdout
    assert seen["channels"]  # the client was connected during the run
    time.sleep(0.5)
    assert processes_with_marker(marker) == []
    from car_bag.live_node import port_problem

    assert port_problem("127.0.0.1", seen["port"]) == ""


def _car_run(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "car_tools.cli", "run", "default", *args], capture_output=True,
                          text=True, timeout=60, env=env)


def test_live_with_headless_is_refused(tmp_path):
    done = _car_run("--headless", "--live", "--out", str(tmp_path / "run"))
    assert done.returncode == 2 and "--live" in done.stderr and "--headless" in done.stderr
    assert not (tmp_path / "run").exists()


def test_a_port_in_use_is_refused_before_the_run(tmp_path):
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        port = sock.getsockname()[1]
        done = _car_run("--live", "--live-port", str(port), "--out", str(tmp_path / "run"))
    assert done.returncode == 2 and "--live-port" in done.stderr, done.stderr
    assert not (tmp_path / "run").exists()
    bad = _car_run("--live", "--live-port", "70000", "--out", str(tmp_path / "run"))
    assert bad.returncode == 2 and "[1, 65535]" in bad.stderr


@pytest.mark.ros
def test_bad_parameters_of_the_node_are_refused(ros_env):
    for param, named in (("port:=70000", "'port'"), ("time_period:=-1.0", "'time_period'")):
        done = subprocess.run([sys.executable, "-m", "car_bag.live_node", "--ros-args", "-p", param],
                              capture_output=True, text=True, timeout=60, env=ros_env)
        assert done.returncode == 2 and named in done.stderr, done.stderr


def test_stamp_of_clock_and_odom_cdr():
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from car_bag.live_node import stamp_ns

    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 12, 345_000_000
    odom = Odometry()
    odom.header.stamp.sec, odom.header.stamp.nanosec = 3, 7
    assert stamp_ns(serialize_message(clock)) == 12_345_000_000
    assert stamp_ns(serialize_message(odom)) == 3_000_000_007
    assert stamp_ns(b"\x00\x01") is None


def test_layout_is_valid_and_names_the_run_topics():
    from car_common import contract

    layout = json.loads(LAYOUT.read_text())
    panels = layout["configById"]
    three_d = [config for key, config in panels.items() if key.startswith("3D!")]
    assert three_d and three_d[0]["followTf"] == contract.ODOM_FRAME
    plots = [config for key, config in panels.items() if key.startswith("Plot!")]
    paths = [series["value"] for plot in plots for series in plot["paths"]]
    assert any(p.startswith(f"/{contract.DRIVE_CMD}.") for p in paths)            # inputs
    assert any(p.startswith("/studio_script/tracking_errors.") for p in paths)    # errors
    script = next(iter(layout["userNodes"].values()))
    assert "/diagnostics" in script["sourceCode"] and "/studio_script/tracking_errors" in script["sourceCode"]

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
