"""Schemas: rosbag2's message-definition layout, type hashes, and decoding by an independent
ros2msg decoder (test/ros2msg_decoder.py) of messages serialised by rclpy."""
from __future__ import annotations

import math
import re

import pytest

pytest.importorskip("rclpy")
from rclpy.serialization import serialize_message  # noqa: E402

from car_bag import schemas  # noqa: E402
from ros2msg_decoder import decode, message_to_dict, parse_schema  # noqa: E402

PROJECT_TYPES = [
    "nav_msgs/msg/Odometry", "sensor_msgs/msg/JointState", "geometry_msgs/msg/TwistStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped", "trajectory_msgs/msg/MultiDOFJointTrajectory",
    "nav_msgs/msg/Path", "geometry_msgs/msg/PoseStamped", "rosgraph_msgs/msg/Clock",
    "diagnostic_msgs/msg/DiagnosticArray", "rcl_interfaces/msg/Log",
]


@pytest.mark.parametrize("type_name", PROJECT_TYPES)
def test_definition_layout(type_name):
    text = schemas.message_definition(type_name)
    assert text.startswith(schemas.msg_text(type_name))
    names = re.findall(r"\n={80}\nMSG: (\S+)\n", text)
    assert len(names) == len(set(names)), "each dependency once"
    assert all(re.fullmatch(r"[a-z_]+/[A-Za-z0-9]+", n) for n in names)
    for name in names:  # each section holds exactly that type's .msg text
        section = text.split(f"\n{'=' * 80}\nMSG: {name}\n", 1)[1].split(f"\n{'=' * 80}\n", 1)[0]
        assert section == schemas.msg_text(name)
    # Every referenced type is defined (closure), and the root is not repeated.
    root, definitions = parse_schema(type_name, text)
    for fields in definitions.values():
        for f in fields:
            if "/" in f.base:
                assert f.base in definitions, f"{f.base} missing"
    assert f"MSG: {root}\n" not in text


def test_odometry_dependencies_in_rosbag2_order():
    names = re.findall(r"MSG: (\S+)", schemas.message_definition("nav_msgs/msg/Odometry"))
    assert names == ["geometry_msgs/PoseWithCovariance", "geometry_msgs/Pose", "geometry_msgs/Point",
                     "geometry_msgs/Quaternion", "geometry_msgs/TwistWithCovariance",
                     "geometry_msgs/Twist", "geometry_msgs/Vector3", "std_msgs/Header",
                     "builtin_interfaces/Time"]


def test_type_hash_and_names():
    h = schemas.type_hash("nav_msgs/Odometry")
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", h)
    assert h == schemas.type_hash("nav_msgs/msg/Odometry")
    assert h != schemas.type_hash("sensor_msgs/msg/JointState")
    assert schemas.full_type_name("nav_msgs/Odometry") == "nav_msgs/msg/Odometry"
    with pytest.raises(ValueError):
        schemas.split_type_name("Odometry")
    with pytest.raises(ValueError):
        schemas.message_class("nosuch_msgs/msg/Thing")


def _samples():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PoseStamped, Transform, Twist, TwistStamped
    from nav_msgs.msg import Odometry, Path
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

    odom = Odometry()
    odom.header.stamp.sec, odom.header.stamp.nanosec = 12, 345
    odom.header.frame_id = "odom"
    odom.child_frame_id = "base_link"
    odom.pose.pose.position.x = -1.25
    odom.pose.covariance[7] = 0.5
    odom.twist.twist.angular.z = math.pi
    js = JointState(name=["steering", "rear_wheel"], position=[0.1, -2.0], velocity=[0.0, 3.5])
    js.header.frame_id = "x" * 7
    traj = MultiDOFJointTrajectory(joint_names=["base_link"])
    for i in range(3):
        point = MultiDOFJointTrajectoryPoint(transforms=[Transform()], velocities=[Twist()] * 2)
        point.transforms[0].translation.x = float(i)
        point.time_from_start.sec = i
        traj.points.append(point)
    path = Path(poses=[PoseStamped() for _ in range(4)])
    path.poses[2].pose.orientation.w = 1.0
    diag = DiagnosticArray(status=[DiagnosticStatus(level=b"\x01", name="controller", message="ok",
                                                    values=[KeyValue(key="e", value="0.1")])])
    twist = TwistStamped()
    twist.twist.linear.x = 0.5
    clock = Clock()
    clock.clock.sec = 99
    return [odom, js, traj, path, diag, twist, clock]


@pytest.mark.parametrize("msg", _samples(), ids=lambda m: type(m).__name__)
def test_independent_decoder_reads_rclpy_cdr(msg):
    module = type(msg).__module__.split(".")[0]
    type_name = f"{module}/msg/{type(msg).__name__}"
    decoded = decode(type_name, schemas.message_definition(type_name), serialize_message(msg))
    assert decoded == message_to_dict(msg)
