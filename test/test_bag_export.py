"""trajectory_from_bag and car bag export --csv."""
from __future__ import annotations

import argparse
import csv
import math

import numpy as np
import pytest

pytest.importorskip("rclpy")
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from car_bag.cli import add_arguments, run  # noqa: E402
from car_bag.export import find_topic, trajectory_from_bag  # noqa: E402
from car_bag.writer import BagWriter  # noqa: E402
from car_common.frames import yaw_to_quaternion  # noqa: E402

DT_NS = 10_000_000


def stamped(msg, k):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * DT_NS, 1_000_000_000)
    return msg


def make_bag(folder, n=100, namespace="", skip_cmd=(), skip_joint=()):
    w = BagWriter(folder)
    odom_t, joint_t, cmd_t = (f"{namespace}/odom", f"{namespace}/joint_states", f"{namespace}/drive_cmd")
    w.add_topic(odom_t, "nav_msgs/msg/Odometry")
    w.add_topic(joint_t, "sensor_msgs/msg/JointState")
    w.add_topic(cmd_t, "sensor_msgs/msg/JointState")
    for k in range(n):
        theta = 0.1 * k  # passes +-pi: the quaternion wraps it, the export unwraps it
        o = stamped(Odometry(), k)
        o.pose.pose.position.x, o.pose.pose.position.y = math.cos(theta), 2.0 * k
        qx, qy, qz, qw = yaw_to_quaternion(theta)
        o.pose.pose.orientation.z, o.pose.pose.orientation.w = qz, qw
        w.write(odom_t, serialize_message(o), k * DT_NS + 1)
        if k not in skip_joint:
            j = stamped(JointState(name=["rear_wheel", "steering"], position=[5.0, 0.01 * k]), k)
            w.write(joint_t, serialize_message(j), k * DT_NS + 2)
        if k not in skip_cmd:
            # the answer arrives later (log time), but carries the stamp of the state it answers
            c = stamped(JointState(name=["drive", "steering"], velocity=[1.0 + k, -float(k)]), k)
            w.write(cmd_t, serialize_message(c), k * DT_NS + 5 * DT_NS)
    w.close()


def test_trajectory_columns(tmp_path):
    make_bag(tmp_path / "run")
    tr = trajectory_from_bag(tmp_path / "run")
    k = np.arange(100)
    assert set(tr) == {"t", "x", "y", "theta", "phi", "v1", "v2"}
    np.testing.assert_allclose(tr["t"], k * DT_NS * 1e-9)
    np.testing.assert_allclose(tr["theta"], 0.1 * k, atol=1e-12)
    np.testing.assert_allclose(tr["y"], 2.0 * k)
    np.testing.assert_allclose(tr["phi"], 0.01 * k)
    np.testing.assert_array_equal(tr["v1"], 1.0 + k)
    np.testing.assert_array_equal(tr["v2"], -k.astype(float))


def test_missing_samples_hold_and_interpolate(tmp_path):
    make_bag(tmp_path / "run", n=10, skip_cmd=(0, 4), skip_joint=(5,))
    tr = trajectory_from_bag(tmp_path / "run")
    assert tr["v1"][0] == 0.0 and tr["v1"][4] == tr["v1"][3] == 4.0
    assert tr["phi"][5] == pytest.approx(0.05)
    assert all(np.isfinite(tr[c]).all() for c in tr)


def test_namespaces(tmp_path):
    make_bag(tmp_path / "ns", n=5, namespace="/car1")
    assert len(trajectory_from_bag(tmp_path / "ns", namespace="car1")["t"]) == 5
    assert len(trajectory_from_bag(tmp_path / "ns")["t"]) == 5
    with pytest.raises(ValueError, match="several"):
        find_topic(["/a/odom", "/b/odom"], "odom")
    assert find_topic(["/a/odom", "/b/odom"], "odom", "b") == "/b/odom"


def test_cli_export_csv(tmp_path, capsys):
    make_bag(tmp_path / "run", n=20)
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert run(parser.parse_args(["export", str(tmp_path / "run"), "--csv",
                                  "--out", str(tmp_path / "csv")])) == 0
    with open(tmp_path / "csv" / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 20 and list(rows[0]) == ["t", "x", "y", "theta", "phi", "v1", "v2"]
    assert float(rows[3]["v1"]) == 4.0
    with open(tmp_path / "csv" / "drive_cmd.csv") as f:
        cmd = list(csv.DictReader(f))
    assert len(cmd) == 20 and cmd[2]["velocity"] == "3.0;-2.0"
    assert int(cmd[2]["log_time_ns"]) == 2 * DT_NS + 5 * DT_NS
    with open(tmp_path / "csv" / "odom.csv") as f:
        odom = list(csv.DictReader(f))
    assert float(odom[1]["pose.pose.position.y"]) == 2.0


def test_cli_export_is_lf_only(tmp_path):
    make_bag(tmp_path / "run", n=5)
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert run(parser.parse_args(["export", str(tmp_path / "run"), "--csv", "--out", str(tmp_path / "csv")])) == 0
    files = sorted((tmp_path / "csv").iterdir())
    assert {f.name for f in files} == {"odom.csv", "joint_states.csv", "drive_cmd.csv", "trajectory.csv"}
    for f in files:
        data = f.read_bytes()
        assert b"\r" not in data and data.endswith(b"\n") and b"messages]" not in data, f.name
    with open(tmp_path / "csv" / "odom.csv", newline="") as f:
        odom = list(csv.DictReader(f))
    assert len(odom) == 5
    assert [c for c in odom[0] if c.startswith("pose.covariance.")] == [f"pose.covariance.{i}" for i in range(36)]
    assert float(odom[4]["pose.pose.orientation.w"]) == yaw_to_quaternion(0.4)[3]
    assert odom[2]["header.stamp.nanosec"] == str(2 * DT_NS)
