"""A ``reference_trajectory`` (trajectory_msgs/MultiDOFJointTrajectory) read into arrays (ROS).

From the planner: the table's first ``HEAD_SAMPLES`` (2000) nodes (all of them if fewer), exact,
so its size is bounded; from another publisher: any length. Read from the CDR bytes
(:func:`trajectory_arrays_from_cdr`, numpy views for the single-joint layout, rclpy's deserializer
otherwise) or from a message object (:func:`trajectory_arrays_from_msg`); both give the same
arrays. The layout and the direction rule are in :mod:`car_control.nodes.reference_wire`.

Parsers never raise: they return ``(value, "")`` or ``(None, reason)`` for an empty, non-finite,
non-monotonic or otherwise malformed message, so a node can drop it, count it and carry on.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from trajectory_msgs.msg import MultiDOFJointTrajectory

from car_common.contract import BASE_FRAME
from car_common.ros.codecs import time_to_ns

#: The one joint of a reference trajectory: the car's base (the rear-axle midpoint).
BASE_JOINT = BASE_FRAME
#: Field names of the float64 sample arrays of a trajectory, in wire order.
TRAJECTORY_ARRAYS = ("x", "y", "theta", "dx", "dy", "dtheta", "ddx", "ddy", "ddtheta")


def infer_direction(theta: np.ndarray, dx: np.ndarray, dy: np.ndarray, threshold: float = 1e-9) -> int:
    """+1 forward, -1 backward: the sign of the velocity along the heading at the first sample
    where it exceeds ``threshold`` (m/s) in size; +1 if there is none (see the module docstring)."""
    along = np.cos(theta) * dx + np.sin(theta) * dy
    moving = np.abs(along) > threshold
    if not moving.any():
        return 1
    return -1 if along[int(np.argmax(moving))] < 0.0 else 1


def trajectory_arrays_from_msg(msg: MultiDOFJointTrajectory) -> tuple[dict[str, Any] | None, str]:
    """The trajectory's arrays (``times_ns``, ``x`` ... ``ddtheta``, ``start_time_ns``,
    ``direction``) from a message, or ``(None, reason)``."""
    try:
        names = list(msg.joint_names)
        if BASE_JOINT not in names:
            return None, f"joint_names must include {BASE_JOINT!r}, got {names}"
        j = names.index(BASE_JOINT)
        points = msg.points
        n = len(points)
        if n == 0:
            return None, "trajectory has no points"
        times = np.empty(n, dtype=np.int64)
        data = np.empty((n, 9), dtype=np.float64)  # x, y, qx, qy, qz, qw, dx, dy, dtheta
        accel = np.empty((n, 3), dtype=np.float64)
        for i, p in enumerate(points):
            if len(p.transforms) <= j or len(p.velocities) <= j or len(p.accelerations) <= j:
                return None, f"point {i} lacks transforms/velocities/accelerations for {BASE_JOINT!r}"
            tr, v, a = p.transforms[j], p.velocities[j], p.accelerations[j]
            d = p.time_from_start
            times[i] = int(d.sec) * 1_000_000_000 + int(d.nanosec)
            q = tr.rotation
            data[i] = (tr.translation.x, tr.translation.y, q.x, q.y, q.z, q.w,
                       v.linear.x, v.linear.y, v.angular.z)
            accel[i] = (a.linear.x, a.linear.y, a.angular.z)
        return arrays_from_columns(times, data, accel, time_to_ns(msg.header.stamp))
    except Exception as exc:  # noqa: BLE001 - a parser never raises
        return None, f"malformed trajectory: {exc}"


def arrays_from_columns(times: np.ndarray, data: np.ndarray, accel: np.ndarray, start_time_ns: int
                         ) -> tuple[dict[str, Any] | None, str]:
    """Checks and arrays shared by the message and the CDR readers. ``data`` columns: x, y, qx, qy,
    qz, qw, dx, dy, dtheta; ``accel``: ddx, ddy, ddtheta."""
    n = times.size
    bad = ~(np.all(np.isfinite(data), axis=1) & np.all(np.isfinite(accel), axis=1))
    if bad.any():
        return None, f"non-finite value at point {int(np.argmax(bad))}"
    if n > 1 and not np.all(np.diff(times) > 0):
        i = int(np.argmax(np.diff(times) <= 0)) + 1
        return None, f"time_from_start not strictly increasing at point {i}"
    zero_q = np.all(data[:, 2:6] == 0.0, axis=1)
    if zero_q.any():
        return None, f"zero quaternion at point {int(np.argmax(zero_q))}"
    qx, qy, qz, qw = data[:, 2], data[:, 3], data[:, 4], data[:, 5]
    # quaternion_to_yaw, vectorised (same formula as car_common.frames): theta in (-pi, pi].
    theta = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    arrays: dict[str, Any] = {
        "times_ns": np.ascontiguousarray(times, dtype=np.int64),
        "x": data[:, 0].copy(), "y": data[:, 1].copy(), "theta": theta,
        "dx": data[:, 6].copy(), "dy": data[:, 7].copy(), "dtheta": data[:, 8].copy(),
        "ddx": accel[:, 0].copy(), "ddy": accel[:, 1].copy(), "ddtheta": accel[:, 2].copy(),
        "start_time_ns": int(start_time_ns),
    }
    arrays["direction"] = infer_direction(theta, arrays["dx"], arrays["dy"])
    return arrays, ""


# One MultiDOFJointTrajectoryPoint of a single joint in little-endian CDR, starting 8-aligned
# (offsets relative to the CDR origin, i.e. after the 4-byte encapsulation header): 184 bytes.
_POINT_DTYPE = np.dtype({
    "names": ["n_tr", "tr", "n_vel", "vel", "n_acc", "acc", "sec", "nanosec"],
    "formats": ["<u4", ("<f8", 7), "<u4", ("<f8", 6), "<u4", ("<f8", 6), "<i4", "<u4"],
    "offsets": [0, 8, 64, 72, 120, 128, 176, 180], "itemsize": 184})
# The same point starting at 4 (mod 8): no padding before its first doubles, 180 bytes.
_POINT_DTYPE_ODD = np.dtype({
    "names": ["n_tr", "tr", "n_vel", "vel", "n_acc", "acc", "sec", "nanosec"],
    "formats": ["<u4", ("<f8", 7), "<u4", ("<f8", 6), "<u4", ("<f8", 6), "<i4", "<u4"],
    "offsets": [0, 4, 60, 68, 116, 124, 172, 176], "itemsize": 180})


def _cdr_string_end(buf: bytes, pos: int) -> int:
    """Offset just past a CDR string at ``pos`` (origin 4; ``pos`` already 4-aligned)."""
    (length,) = np.frombuffer(buf, dtype="<u4", count=1, offset=pos)
    end = pos + 4 + int(length)
    if end > len(buf):
        raise ValueError("string runs past the end")
    return end


def _align4(pos: int) -> int:
    return 4 + ((pos - 4 + 3) & ~3)


def _fast_cdr_columns(buf: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
    """``(times, data, accel, start_time_ns)`` of a little-endian CDR trajectory with the single
    joint ``base_link`` and one transform, velocity and acceleration per point (what the planner
    sends), read with numpy views in O(1) Python operations; None for any other layout."""
    if len(buf) < 16 or buf[0:2] != b"\x00\x01":
        return None
    sec, nanosec = np.frombuffer(buf, dtype="<i4", count=1, offset=4)[0], \
        np.frombuffer(buf, dtype="<u4", count=1, offset=8)[0]
    pos = _cdr_string_end(buf, 12)                       # header.frame_id
    pos = _align4(pos)
    (names,) = np.frombuffer(buf, dtype="<u4", count=1, offset=pos)
    if int(names) != 1:
        return None
    pos = _align4(pos + 4)
    name_end = _cdr_string_end(buf, pos)
    if buf[pos + 4:name_end] != BASE_JOINT.encode() + b"\x00":
        return None
    pos = _align4(name_end)
    (count,) = np.frombuffer(buf, dtype="<u4", count=1, offset=pos)
    n = int(count)
    pos += 4
    if n == 0:
        return None
    parts = []
    if (pos - 4) % 8 == 4:                               # only the first point can start odd
        parts.append(np.frombuffer(buf, dtype=_POINT_DTYPE_ODD, count=1, offset=pos))
        pos += _POINT_DTYPE_ODD.itemsize
        n -= 1
    if pos + n * _POINT_DTYPE.itemsize != len(buf):
        return None
    if n:
        parts.append(np.frombuffer(buf, dtype=_POINT_DTYPE, count=n, offset=pos))
    fields = ("n_tr", "n_vel", "n_acc")
    tr = np.concatenate([p["tr"] for p in parts])
    if not all(np.all(p[f] == 1) for p in parts for f in fields):
        return None
    vel = np.concatenate([p["vel"] for p in parts])
    acc = np.concatenate([p["acc"] for p in parts])
    times = (np.concatenate([p["sec"] for p in parts]).astype(np.int64) * 1_000_000_000
             + np.concatenate([p["nanosec"] for p in parts]).astype(np.int64))
    data = np.column_stack((tr[:, 0], tr[:, 1], tr[:, 3], tr[:, 4], tr[:, 5], tr[:, 6],
                            vel[:, 0], vel[:, 1], vel[:, 5]))
    accel = np.column_stack((acc[:, 0], acc[:, 1], acc[:, 5]))
    return times, data, accel, int(sec) * 1_000_000_000 + int(nanosec)


def trajectory_arrays_from_cdr(data: bytes) -> tuple[dict[str, Any] | None, str]:
    """As :func:`trajectory_arrays_from_msg`, from the serialized message (a raw subscription).

    The planner's layout (one joint ``base_link``, one transform/velocity/acceleration per point,
    little-endian) is read with numpy views: a 100k-point message in milliseconds, where rclpy's
    deserialization into Python point objects takes seconds. Any other layout goes through
    rclpy's deserializer and :func:`trajectory_arrays_from_msg` (same results, slower)."""
    try:
        buf = bytes(data)
        fast = _fast_cdr_columns(buf)
    except Exception:  # noqa: BLE001 - a malformed buffer: let the full deserializer judge it
        fast = None
    if fast is not None:
        return arrays_from_columns(*fast)
    try:
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(buf, MultiDOFJointTrajectory)
    except Exception as exc:  # noqa: BLE001
        return None, f"malformed trajectory: not a CDR trajectory_msgs/MultiDOFJointTrajectory ({exc})"
    return trajectory_arrays_from_msg(msg)

