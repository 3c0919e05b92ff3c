"""Planar pose conventions shared by the nodes and the headless runner (REP 103, pure)."""
from __future__ import annotations

import math


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``yaw`` (rad) about z."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad, in (-pi, pi]) of a quaternion; roll and pitch are ignored."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def through_quaternion(yaw: float) -> float:
    """``yaw`` as a subscriber of the odometry message sees it (wrapped, rounded as on the wire)."""
    return quaternion_to_yaw(*yaw_to_quaternion(yaw))


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def wrap_angle_atan2(angle: float) -> float:
    """``angle`` wrapped into [-pi, pi] as ``atan2(sin angle, cos angle)``: the angle of
    :func:`wrap_angle`, but not always to the last bit (and +pi may stay +pi). The trajectory
    references (:mod:`car_control.reference.trajectory`, ``tracking_errors``) have always wrapped
    this way; they keep it so that their numbers stay bit for bit (``car paper`` differs in the
    last bit with :func:`wrap_angle`)."""
    return math.atan2(math.sin(angle), math.cos(angle))


def to_frame(x: float, y: float, theta: float, frame_x: float, frame_y: float, frame_theta: float
             ) -> tuple[float, float, float]:
    """A pose expressed in the frame whose origin is ``(frame_x, frame_y, frame_theta)``."""
    c, s = math.cos(frame_theta), math.sin(frame_theta)
    dx, dy = x - frame_x, y - frame_y
    return (c * dx + s * dy, -s * dx + c * dy, wrap_angle(theta - frame_theta))


def from_frame(x: float, y: float, theta: float, frame_x: float, frame_y: float, frame_theta: float
               ) -> tuple[float, float, float]:
    """Inverse of :func:`to_frame`."""
    c, s = math.cos(frame_theta), math.sin(frame_theta)
    return (frame_x + c * x - s * y, frame_y + s * x + c * y, theta + frame_theta)
