"""car_bag.flatten: messages as CSV columns, and export of message arrays into tables of their own."""
from __future__ import annotations

import csv

import pytest

pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import Image, JointState  # noqa: E402

from car_bag.export import export_csv  # noqa: E402
from car_bag.flatten import flatten_message  # noqa: E402
from car_bag.writer import BagWriter  # noqa: E402


def test_nested_and_fixed_arrays_are_columns():
    o = Odometry()
    o.header.frame_id = "odom"
    o.pose.pose.position.x = 0.1 + 0.2
    o.pose.covariance[7] = 2.5
    flat = flatten_message(o)
    assert flat.children == {}
    row = flat.row
    assert row["header.frame_id"] == "odom" and row["child_frame_id"] == ""
    assert row["pose.pose.position.x"] == repr(0.1 + 0.2)  # shortest exact repr
    assert row["pose.covariance.7"] == "2.5" and "pose.covariance.36" not in row
    assert row["twist.covariance.35"] == "0.0"
    assert not any(isinstance(v, str) and v.startswith("[") for v in row.values())


def test_variable_arrays_are_joined():
    j = JointState(name=["drive", "steering"], velocity=[1.0, float("nan")])
    row = flatten_message(j).row
    assert row["name"] == "drive;steering" and row["velocity"] == "1.0;nan" and row["position"] == ""
    img = Image(height=1, width=3, encoding="mono8", data=[0, 16, 255])
    assert flatten_message(img).row["data"] == "0010ff"


def test_message_arrays_get_tables_with_indices():
    arr = DiagnosticArray()
    for k in range(2):
        arr.status.append(DiagnosticStatus(level=DiagnosticStatus.WARN, name=f"s{k}",
                                           values=[KeyValue(key="a", value=str(k)), KeyValue(key="b", value="x")]))
    flat = flatten_message(arr)
    assert flat.row["status.len"] == 2
    status = flat.children["status"]
    assert [r["status.index"] for r in status] == [0, 1]
    assert status[1]["status.name"] == "s1" and status[1]["status.level"] == 1 and status[1]["status.values.len"] == 2
    values = flat.children["status.values"]
    assert [(r["status.index"], r["status.values.index"], r["status.values.key"]) for r in values] == [
        (0, 0, "a"), (0, 1, "b"), (1, 0, "a"), (1, 1, "b")]
    assert values[2]["status.values.value"] == "1"


def test_export_writes_a_table_per_message_array(tmp_path):
    w = BagWriter(tmp_path / "bag")
    w.add_topic("/car1/driven_path", "nav_msgs/msg/Path")
    for k in range(3):
        path = Path()
        path.header.frame_id = "odom"
        for i in range(k + 1):
            p = PoseStamped()
            p.header.frame_id = "odom"
            p.pose.position.x = float(i)
            path.poses.append(p)
        w.write("/car1/driven_path", serialize_message(path), 1000 + k)
    w.close()
    files = export_csv(tmp_path / "bag", tmp_path / "csv")
    assert sorted(f.name for f in files) == ["car1__driven_path.csv", "car1__driven_path.poses.csv"]
    with open(tmp_path / "csv" / "car1__driven_path.csv", newline="") as f:
        top = list(csv.DictReader(f))
    assert [r["poses.len"] for r in top] == ["1", "2", "3"]
    with open(tmp_path / "csv" / "car1__driven_path.poses.csv", newline="") as f:
        poses = list(csv.DictReader(f))
    assert list(poses[0])[:2] == ["log_time_ns", "poses.index"]
    assert len(poses) == 6 and poses[-1]["poses.pose.position.x"] == "2.0" and poses[-1]["log_time_ns"] == "1002"
    assert poses[-1]["poses.header.frame_id"] == "odom"
    for f in files:
        assert b"\r" not in f.read_bytes()
