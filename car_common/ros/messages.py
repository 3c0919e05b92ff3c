"""Conversions between the simulator's topics and plain numbers (the wire contract, design.md).

- ``odom`` (nav_msgs/Odometry): rear-axle midpoint in ``odom``, child ``base_link``;
  twist.linear.x = v1, twist.angular.z = theta'.
- ``joint_states`` (sensor_msgs/JointState): ``steering`` (position phi, velocity phi'),
  ``rear_wheel`` (angle, rate); same stamp as ``odom``.
- ``drive_cmd`` (sensor_msgs/JointState): names ``[drive, steering]``, velocity ``[v1, v2]``;
  when ``position`` is non-empty its ``steering`` entry is a steering-angle set-point (rad) and the
  steering velocity is ignored. Stamped with the time of the state it answers.

Parsers never raise on bad input: they return ``None`` and a reason, so nodes can drop and count.
Time is carried as integer nanoseconds everywhere, so stamps compare exactly.
"""
from __future__ import annotations

import math
from typing import Sequence

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from car_common.contract import DRIVE_JOINT, REAR_WHEEL_JOINT, STEERING_JOINT
from car_common.frames import quaternion_to_yaw, yaw_to_quaternion
from car_common.types import DriveCommand, Measurement, State


NON_FINITE = "non-finite value"
DRIVE = DRIVE_JOINT
STEERING = STEERING_JOINT
REAR_WHEEL = REAR_WHEEL_JOINT


def ns_to_time(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def time_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def make_odom(stamp_ns: int, m: Measurement, frame_id: str = "odom", child_frame_id: str = "base_link",
              msg: Odometry | None = None) -> Odometry:
    """The odometry message of ``m``; pass ``msg`` to refill a message instead of allocating one."""
    if msg is None:
        msg = Odometry()
        msg.header.frame_id = frame_id
        msg.child_frame_id = child_frame_id
    msg.header.stamp.sec = int(stamp_ns // 1_000_000_000)
    msg.header.stamp.nanosec = int(stamp_ns % 1_000_000_000)
    p = msg.pose.pose
    p.position.x, p.position.y = float(m.x), float(m.y)
    qx, qy, qz, qw = yaw_to_quaternion(m.theta)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = qx, qy, qz, qw
    msg.twist.twist.linear.x = float(m.drive_velocity)
    msg.twist.twist.angular.z = float(m.yaw_rate)
    return msg


def make_joint_states(stamp_ns: int, m: Measurement, drive_velocity_to_wheel_rate: float,
                      msg: JointState | None = None) -> JointState:
    """The joint states of ``m``; pass ``msg`` to refill a message instead of allocating one."""
    if msg is None:
        msg = JointState()
        msg.name = [STEERING, REAR_WHEEL]
    msg.header.stamp.sec = int(stamp_ns // 1_000_000_000)
    msg.header.stamp.nanosec = int(stamp_ns % 1_000_000_000)
    msg.position = [float(m.phi), float(m.rear_wheel_angle)]
    msg.velocity = [float(m.steering_rate), float(m.drive_velocity * drive_velocity_to_wheel_rate)]
    return msg


def make_drive_cmd(stamp_ns: int, drive_velocity: float, steering_rate: float,
                   steering_angle: float | None = None) -> JointState:
    msg = JointState()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.name = [DRIVE, STEERING]
    msg.velocity = [float(drive_velocity), float(steering_rate)]
    if steering_angle is not None:
        msg.position = [0.0, float(steering_angle)]
    return msg


def _index(names: Sequence[str], name: str) -> int | None:
    try:
        return list(names).index(name)
    except ValueError:
        return None


def parse_drive_cmd(msg: JointState) -> tuple[DriveCommand | None, str]:
    """``(command, "")`` or ``(None, reason)`` for a malformed or non-finite message."""
    return parse_drive_fields(list(msg.name), list(msg.velocity), list(msg.position))


def parse_drive_fields(names: Sequence[str], velocity: Sequence[float], position: Sequence[float]
                       ) -> tuple[DriveCommand | None, str]:
    """:func:`parse_drive_cmd` on the fields of the message (as :mod:`car_common.ros.state_wire` reads them)."""
    i_drive, i_steer = _index(names, DRIVE), _index(names, STEERING)
    if i_drive is None or i_steer is None:
        return None, f"names must include {DRIVE!r} and {STEERING!r}, got {list(names)}"
    if len(velocity) != len(names):
        return None, f"velocity has {len(velocity)} entries for {len(names)} names"
    if position and len(position) != len(names):
        return None, f"position has {len(position)} entries for {len(names)} names"
    v1, v2 = float(velocity[i_drive]), float(velocity[i_steer])
    angle = float(position[i_steer]) if position else None
    values = [v1, v2] if angle is None else [v1, angle]
    if not all(math.isfinite(v) for v in values):
        return None, NON_FINITE
    if angle is not None:
        return DriveCommand(v1, 0.0, angle), ""
    return DriveCommand(v1, v2), ""




def state_from_fields(x: float, y: float, qx: float, qy: float, qz: float, qw: float,
                      joint_names: Sequence[str], joint_positions: Sequence[float]) -> tuple[State | None, str]:
    """The measured state ``(x, y, theta, phi)`` from the fields of a matching odom/joint_states pair (as :mod:`car_common.ros.state_wire` reads them)."""
    if not all(math.isfinite(v) for v in (x, y, qx, qy, qz, qw)):
        return None, "non-finite odometry"
    if qx == qy == qz == qw == 0.0:
        return None, "zero quaternion"
    i = _index(joint_names, STEERING)
    if i is None or i >= len(joint_positions):
        return None, f"joint_states has no {STEERING!r} position"
    phi = float(joint_positions[i])
    if not math.isfinite(phi):
        return None, "non-finite steering angle"
    return (float(x), float(y), quaternion_to_yaw(qx, qy, qz, qw), phi), ""
