"""Conversions between the planner's references and their ROS messages (packing only, no math).

The three reference topics of design.md, each latched (TRANSIENT_LOCAL):

``reference_spec`` (std_msgs/String, JSON) <-> the planner's trajectory as a lazy ``CurveTrajectory``
    - ``{"format": "car_like_robot/reference_spec/1", "kind": "trajectory", "curve", "params",
      "start_time", "direction", "duration", "sample_period", "wheelbase", "samples",
      "start_time_ns", "end_time_ns", "head_samples", "head_end_ns"}``: the arguments of
      ``reference_builder.build_reference`` (floats written exactly), the table's node count and
      end, and the size and last node time of the head published on ``reference_trajectory``.
    - The receiver builds the trajectory with that very call (:func:`spec_to_trajectory`), so it
      samples exactly what the planner and the headless runner sample; the message and the object
      are O(1) in the run's duration. A ``reference_trajectory`` matching the spec's head
      (:func:`is_head_of`) is then redundant; any other trajectory stands on its own.
    - The planner publishes the spec before the head. Should a controller get the head first, it
      answers from the head until the spec arrives: the same nodes, so the same samples up to the
      head's last node (theta through the quaternion, to ~1e-16).

``reference_trajectory`` (trajectory_msgs/MultiDOFJointTrajectory) <-> :class:`SampledTrajectory`
    - From the planner: the table's first ``HEAD_SAMPLES`` (2000) nodes (all of them if fewer),
      exact, so its size is bounded; from another publisher: any length. Read from the CDR bytes
      (:func:`trajectory_arrays_from_cdr`, numpy views for the single-joint layout, rclpy's
      deserializer otherwise) or from a message object; both give the same arrays.
    - ``joint_names = ["base_link"]``; ``header.frame_id = "odom"``;
      ``header.stamp`` = the trajectory's start time (``start_time_ns``, sim time);
    - one point per sample ``i``: ``time_from_start = times_ns[i]`` (exact integer ns),
      ``transforms[0]`` = translation ``(x, y, 0)`` and rotation = yaw ``theta`` as a quaternion,
      ``velocities[0]``: ``linear.x = dx``, ``linear.y = dy``, ``angular.z = dtheta``,
      ``accelerations[0]``: ``linear.x = ddx``, ``linear.y = ddy``, ``angular.z = ddtheta``.
    - Direction rule (the message has no field for it): ``theta`` is the *car's* heading (22),
      so where a backward trajectory (v < 0 in (21)) moves, its heading is opposite to its
      velocity. The receiver takes the FIRST sample whose velocity along the heading
      ``cos(theta) dx + sin(theta) dy`` exceeds 1e-9 m/s in size and reads ``direction = -1`` if
      it is negative, else ``+1`` (a cusp trajectory starts in its declared direction); a
      trajectory that never moves is read as forward (at rest the direction has no effect on the
      reference, since the heading is carried).
    - Heading on the wire is a quaternion, so it arrives as ``quaternion_to_yaw`` in (-pi, pi]:
      exact (to ~1e-16) for headings already in that range, as the trajectory table stores them
      ((22) via ``atan2``); a heading outside it comes back wrapped (the same angle). Every other
      array is carried bit-exactly (float64 fields, integer nanoseconds).

``reference_path`` (nav_msgs/Path) <-> path points ``(xs, ys)``
    - ``header.frame_id = "odom"``, ``header.stamp`` = the given stamp (the planner uses the start
      time); every pose carries the same header, position ``(x_i, y_i, 0)`` and the yaw of the
      chord tangent (central differences; for display only, the receiver uses positions only).
    - The receiver rebuilds the path from the positions exactly as the headless run does
      (:func:`path_from_points`).

``goal_pose`` (geometry_msgs/PoseStamped) <-> :class:`Goal`: position ``(x, y)``, yaw ``theta``.

Parsers never raise: they return ``(value, "")`` or ``(None, reason)`` for an empty, non-finite,
non-monotonic or otherwise malformed message, so a node can drop it, count it and carry on.
"""
from __future__ import annotations

import json
import math
from typing import Any, Sequence

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseStamped, Transform, Twist
from nav_msgs.msg import Path
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from car_control.reference_types import Goal
from car_common.frames import quaternion_to_yaw, yaw_to_quaternion
from car_common.ros.codecs import ns_to_time, time_to_ns

BASE_JOINT = "base_link"
FRAME_ID = "odom"
#: Field names of the float64 sample arrays of a trajectory, in wire order.
TRAJECTORY_ARRAYS = ("x", "y", "theta", "dx", "dy", "dtheta", "ddx", "ddy", "ddtheta")


# --------------------------------------------------------------------------- trajectory
def trajectory_to_msg(trajectory: Any, frame_id: str = FRAME_ID) -> MultiDOFJointTrajectory:
    """Pack a trajectory: anything with ``start_time_ns`` and ``columns()`` (``times_ns``, ``x`` ...
    ``ddtheta``), e.g. a :class:`SampledTrajectory` or a window of a ``CurveTrajectory``."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = ns_to_time(int(trajectory.start_time_ns))
    msg.header.frame_id = frame_id
    msg.joint_names = [BASE_JOINT]
    table = trajectory.columns()
    times = [int(t) for t in np.asarray(table["times_ns"], dtype=np.int64).tolist()]
    cols = [np.asarray(table[name], dtype=np.float64).tolist() for name in TRAJECTORY_ARRAYS]
    points = []
    for t, x, y, theta, dx, dy, dtheta, ddx, ddy, ddtheta in zip(times, *cols):
        pose = Transform()
        pose.translation.x, pose.translation.y = x, y
        q = pose.rotation
        q.x, q.y, q.z, q.w = yaw_to_quaternion(theta)
        velocity = Twist()
        velocity.linear.x, velocity.linear.y, velocity.angular.z = dx, dy, dtheta
        acceleration = Twist()
        acceleration.linear.x, acceleration.linear.y, acceleration.angular.z = ddx, ddy, ddtheta
        point = MultiDOFJointTrajectoryPoint(transforms=[pose], velocities=[velocity],
                                             accelerations=[acceleration])
        point.time_from_start = Duration(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
        points.append(point)
    msg.points = points
    return msg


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
        return _arrays_from_columns(times, data, accel, time_to_ns(msg.header.stamp))
    except Exception as exc:  # noqa: BLE001 - a parser never raises
        return None, f"malformed trajectory: {exc}"


def _arrays_from_columns(times: np.ndarray, data: np.ndarray, accel: np.ndarray, start_time_ns: int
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
        return _arrays_from_columns(*fast)
    try:
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(buf, MultiDOFJointTrajectory)
    except Exception as exc:  # noqa: BLE001
        return None, f"malformed trajectory: not a CDR trajectory_msgs/MultiDOFJointTrajectory ({exc})"
    return trajectory_arrays_from_msg(msg)


def msg_to_trajectory(msg: MultiDOFJointTrajectory | bytes) -> tuple[Any | None, str]:
    """A :class:`car_control.references.SampledTrajectory` from a message or its serialized bytes
    (:func:`trajectory_arrays_from_cdr`), or ``(None, reason)``."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        arrays, reason = trajectory_arrays_from_cdr(msg)
    else:
        arrays, reason = trajectory_arrays_from_msg(msg)
    if arrays is None:
        return None, reason
    try:
        from car_control.references import SampledTrajectory

        return SampledTrajectory(**arrays), ""
    except Exception as exc:  # noqa: BLE001 - refused by the trajectory's own checks
        return None, f"trajectory refused: {exc}"


# --------------------------------------------------------------------------- reference spec
#: The latched topic (std_msgs/String) the planner describes its trajectory on.
SPEC_TOPIC = "reference_spec"
#: ``format`` of a reference spec.
SPEC_FORMAT = "car_like_robot/reference_spec/1"
#: Nodes of the table the planner puts on ``reference_trajectory`` (its head; bounded whatever the run).
HEAD_SAMPLES = 2000
_SPEC_KEYS = ("curve", "params", "start_time", "direction", "duration", "sample_period", "wheelbase")


def trajectory_spec(curve: str, params: Any, start_time: float, direction: str, duration: float,
                    sample_period: float, wheelbase: float, reference: Any, head: Any) -> str:
    """The ``reference_spec`` text (JSON) of a trajectory reference built by
    ``reference_builder.build_reference("trajectory", curve, params, start_time, direction,
    wheelbase=, sample_period=, duration=)`` (``reference``, a ``CurveTrajectory``), whose first
    nodes ``head`` go on ``reference_trajectory``. Floats are written with ``repr`` (exact)."""
    return json.dumps({
        "format": SPEC_FORMAT, "kind": "trajectory", "curve": str(curve), "params": dict(params or {}),
        "start_time": float(start_time), "direction": str(direction), "duration": float(duration),
        "sample_period": float(sample_period), "wheelbase": float(wheelbase),
        "samples": len(reference), "start_time_ns": int(reference.start_time_ns),
        "end_time_ns": int(reference.end_time_ns),
        "head_samples": len(head), "head_end_ns": int(head.end_time_ns)}, sort_keys=True)


def spec_to_trajectory(text: str) -> tuple[Any | None, str]:
    """The ``CurveTrajectory`` a ``reference_spec`` describes, built by the very call the planner
    and the headless runner make (so its samples are theirs, bit for bit), or ``(None, reason)``.
    The result carries the spec as ``.spec``. Never raises."""
    try:
        spec = json.loads(text)
        if not isinstance(spec, dict) or spec.get("format") != SPEC_FORMAT:
            return None, f"not a {SPEC_FORMAT} JSON object"
        if spec.get("kind") != "trajectory":
            return None, f"spec kind must be trajectory, got {spec.get('kind')!r}"
        missing = [k for k in _SPEC_KEYS + ("samples",) if k not in spec]
        if missing:
            return None, f"spec lacks {', '.join(missing)}"
        if not isinstance(spec["params"], dict):
            return None, "spec params must be a mapping"
        from car_control.reference_builder import build_reference

        reference = build_reference(
            "trajectory", spec["curve"], spec["params"], float(spec["start_time"]), spec["direction"],
            wheelbase=float(spec["wheelbase"]), sample_period=float(spec["sample_period"]),
            duration=float(spec["duration"]))
        if len(reference) != spec["samples"]:
            return None, f"spec says {spec['samples']} samples, it builds {len(reference)}"
        reference.spec = spec
        return reference, ""
    except Exception as exc:  # noqa: BLE001 - a parser never raises
        return None, f"malformed reference spec: {type(exc).__name__}: {exc}"


def is_head_of(trajectory: Any, reference: Any) -> bool:
    """True when ``trajectory`` (a received table) is the head the planner published beside the
    spec of ``reference``: same start, node count and last node time, and the same positions at its
    first and last nodes (carried exactly), so a re-parameterised curve with the same timing is not
    taken for the old one's head."""
    spec = getattr(reference, "spec", None)
    if not spec or not (int(trajectory.start_time_ns) == spec.get("start_time_ns")
                        and len(trajectory) == spec.get("head_samples")
                        and int(trajectory.end_time_ns) == spec.get("head_end_ns")):
        return False
    try:
        for i in (0, len(trajectory) - 1):
            _, row, _, _ = reference._node(i)
            if (float(trajectory.x[i]), float(trajectory.y[i])) != (row[0], row[1]):
                return False
    except Exception:  # noqa: BLE001 - whatever it is, it is not this spec's head
        return False
    return True


# --------------------------------------------------------------------------- path
def path_to_msg(xs: Sequence[float], ys: Sequence[float], stamp_ns: int = 0,
                frame_id: str = FRAME_ID) -> Path:
    """Pack path points; each pose's yaw is the direction of the chord through its neighbours."""
    x = np.asarray(xs, dtype=np.float64)
    y = np.asarray(ys, dtype=np.float64)
    msg = Path()
    msg.header.stamp = ns_to_time(int(stamp_ns))
    msg.header.frame_id = frame_id
    n = len(x)
    if n == 0:
        return msg
    if n > 1:
        ix = np.arange(n)
        ahead, behind = np.minimum(ix + 1, n - 1), np.maximum(ix - 1, 0)
        yaw = np.arctan2(y[ahead] - y[behind], x[ahead] - x[behind]).tolist()
    else:
        yaw = [0.0]
    poses = []
    for px, py, a in zip(x.tolist(), y.tolist(), yaw):
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x, pose.pose.position.y = px, py
        q = pose.pose.orientation
        q.x, q.y, q.z, q.w = yaw_to_quaternion(a)
        poses.append(pose)
    msg.poses = poses
    return msg


def msg_to_path_points(msg: Path, min_points: int = 2) -> tuple[tuple[list[float], list[float]] | None, str]:
    """The path's points ``(xs, ys)`` from a message, or ``(None, reason)``."""
    try:
        n = len(msg.poses)
        if n < min_points:
            return None, f"path has {n} poses, needs at least {min_points}"
        xs = [0.0] * n
        ys = [0.0] * n
        for i, ps in enumerate(msg.poses):
            p = ps.pose.position
            px, py = float(p.x), float(p.y)
            if not (math.isfinite(px) and math.isfinite(py)):
                return None, f"non-finite position at pose {i}"
            xs[i], ys[i] = px, py
        return (xs, ys), ""
    except Exception as exc:  # noqa: BLE001
        return None, f"malformed path: {exc}"


def path_from_points(xs: Sequence[float], ys: Sequence[float]) -> Any:
    """The path object a strategy follows, built from points exactly as the headless run builds it
    (:func:`car_control.reference_builder.path_from_points`: a ``SampledPath``, or a
    ``PathSequence`` when the points reverse direction)."""
    from car_control.reference_builder import path_from_points as build

    return build(xs, ys)


def msg_to_path(msg: Path) -> tuple[Any | None, str]:
    """The rebuilt path object (see :func:`path_from_points`) or ``(None, reason)``."""
    points, reason = msg_to_path_points(msg)
    if points is None:
        return None, reason
    try:
        return path_from_points(*points), ""
    except Exception as exc:  # noqa: BLE001
        return None, f"path refused: {exc}"


# --------------------------------------------------------------------------- goal
def goal_to_msg(goal: Goal, stamp_ns: int = 0, frame_id: str = FRAME_ID) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = ns_to_time(int(stamp_ns))
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y = float(goal.x), float(goal.y)
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(float(goal.theta))
    return msg


def msg_to_goal(msg: PoseStamped) -> tuple[Goal | None, str]:
    """A :class:`Goal` from a pose (yaw in (-pi, pi]), or ``(None, reason)``."""
    try:
        p, q = msg.pose.position, msg.pose.orientation
        values = [float(v) for v in (p.x, p.y, q.x, q.y, q.z, q.w)]
        if not all(math.isfinite(v) for v in values):
            return None, "non-finite goal pose"
        if q.x == q.y == q.z == q.w == 0.0:
            return None, "zero quaternion"
        return Goal(values[0], values[1], quaternion_to_yaw(*values[2:])), ""
    except Exception as exc:  # noqa: BLE001
        return None, f"malformed goal: {exc}"
