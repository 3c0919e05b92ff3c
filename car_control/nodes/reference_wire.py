"""The references' ROS messages, keyed by kind: the ROS part of the table of reference kinds.

:data:`REFERENCE_WIRE` gives, for each :class:`~car_control.reference.kinds.ReferenceKind` of
:data:`~car_control.reference.kinds.REFERENCE_KINDS`, the message type on its topic, how the
planner packs a built reference (``encode``: the messages to publish, in order) and how the
controller reads one back (``decode``); the planner publishes and the controller subscribes from
this table. Every topic is latched (TRANSIENT_LOCAL). Packing only, no math.

``reference_trajectory`` (trajectory_msgs/MultiDOFJointTrajectory) <-> :class:`SampledTrajectory`
    - The planner publishes the ``reference_spec`` first (std_msgs/String,
      :mod:`car_control.reference.spec`: the whole trajectory in O(1)), then the table's head.
    - ``joint_names = ["base_link"]``; ``header.frame_id = "odom"``;
      ``header.stamp`` = the trajectory's start time (``start_time_ns``, sim time);
    - one point per sample ``i``: ``time_from_start = times_ns[i]`` (exact integer ns),
      ``transforms[0]`` = translation ``(x, y, 0)`` and rotation = yaw ``theta`` as a quaternion,
      ``velocities[0]``: ``linear.x = dx``, ``linear.y = dy``, ``angular.z = dtheta``,
      ``accelerations[0]``: ``linear.x = ddx``, ``linear.y = ddy``, ``angular.z = ddtheta``.
    - Read back by :mod:`car_control.nodes.trajectory_wire` (from CDR bytes or a message object).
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
      (:func:`car_control.reference.builder.path_from_points`).

``goal_pose`` (geometry_msgs/PoseStamped) <-> :class:`Goal`: position ``(x, y)``, yaw ``theta``.

Parsers never raise: they return ``(value, "")`` or ``(None, reason)`` for an empty, non-finite,
non-monotonic or otherwise malformed message, so a node can drop it, count it and carry on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseStamped, Transform, Twist
from nav_msgs.msg import Path
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from car_common import contract
from car_common.frames import quaternion_to_yaw, yaw_to_quaternion
from car_common.ros.codecs import ns_to_time
from car_control.nodes.trajectory_wire import (
    BASE_JOINT,
    TRAJECTORY_ARRAYS,
    trajectory_arrays_from_cdr,
    trajectory_arrays_from_msg,
)
from car_control.reference.builder import ReferenceRequest, path_from_points, path_points_of
from car_control.reference.kinds import REFERENCE_KINDS, ReferenceKind
from car_control.reference.spec import HEAD_SAMPLES, trajectory_spec
from car_control.reference.trajectory import SampledTrajectory
from car_control.reference.types import Goal

FRAME_ID = contract.ODOM_FRAME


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



def msg_to_trajectory(msg: MultiDOFJointTrajectory | bytes) -> tuple[Any | None, str]:
    """A :class:`car_control.reference.trajectory.SampledTrajectory` from a message or its serialized bytes
    (:func:`trajectory_arrays_from_cdr`), or ``(None, reason)``."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        arrays, reason = trajectory_arrays_from_cdr(msg)
    else:
        arrays, reason = trajectory_arrays_from_msg(msg)
    if arrays is None:
        return None, reason
    try:
        return SampledTrajectory(**arrays), ""
    except Exception as exc:  # noqa: BLE001 - refused by the trajectory's own checks
        return None, f"trajectory refused: {exc}"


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


def msg_to_path(msg: Path) -> tuple[Any | None, str]:
    """The path object a strategy follows, rebuilt from the points exactly as the headless run
    builds it (:func:`car_control.reference.builder.path_from_points`: a ``SampledPath``, or a
    ``PathSequence`` when the points reverse direction), or ``(None, reason)``."""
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


# --------------------------------------------------------------------------- the table
@dataclass(frozen=True)
class KindWire:
    """The ROS side of one kind of reference.

    ``publishes``: every ``(topic, message type)`` the planner publishes for it, in publication
    order (the last is the kind's own topic); ``encode(reference, request, stamp_ns)``: those
    messages for a reference built from ``request`` (``stamp_ns``: the start time, sim ns);
    ``decode(msg)``: ``(reference, "")`` or ``(None, reason)``, never raising; ``raw``: the
    controller subscribes to the serialized bytes (``decode`` reads CDR); ``counts(reference,
    message)``: sizes for the planner's diagnostics (the first one names its log line).
    """

    kind: ReferenceKind
    message_type: type
    publishes: tuple[tuple[str, type], ...]
    encode: Callable[[Any, ReferenceRequest, int], list[tuple[str, Any]]]
    decode: Callable[[Any], tuple[Any | None, str]]
    counts: Callable[[Any, Any], dict[str, int]]
    raw: bool = False

    @property
    def topic(self) -> str:
        """The kind's topic (from the table of kinds)."""
        return REFERENCE_KINDS[self.kind].topic


def _encode_trajectory(reference: Any, request: ReferenceRequest, stamp_ns: int) -> list[tuple[str, Any]]:
    """The ``reference_spec`` (the whole, O(1)), then the table's first :data:`HEAD_SAMPLES` nodes."""
    head = reference.window(0, HEAD_SAMPLES)
    spec = trajectory_spec(request.curve, request.params, request.start_time, request.direction, request.duration,
                           request.sample_period, request.wheelbase, reference, head)
    return [(contract.REFERENCE_SPEC, String(data=spec)), (contract.REFERENCE_TRAJECTORY, trajectory_to_msg(head))]


def _encode_path(reference: Any, request: ReferenceRequest, stamp_ns: int) -> list[tuple[str, Any]]:
    """The points the path was fitted to (the controller refits them as the builder did)."""
    xs, ys = path_points_of(request)
    return [(contract.REFERENCE_PATH, path_to_msg(xs, ys, stamp_ns))]


def _encode_goal(reference: Any, request: ReferenceRequest, stamp_ns: int) -> list[tuple[str, Any]]:
    return [(contract.GOAL_POSE, goal_to_msg(reference, stamp_ns))]


#: The ROS part of the table of reference kinds.
REFERENCE_WIRE: Mapping[ReferenceKind, KindWire] = MappingProxyType({
    ReferenceKind.TRAJECTORY: KindWire(
        ReferenceKind.TRAJECTORY, MultiDOFJointTrajectory,
        ((contract.REFERENCE_SPEC, String), (contract.REFERENCE_TRAJECTORY, MultiDOFJointTrajectory)),
        _encode_trajectory, msg_to_trajectory,
        lambda reference, msg: {"samples": len(reference), "published_samples": len(msg.points)}, raw=True),
    ReferenceKind.PATH: KindWire(
        ReferenceKind.PATH, Path, ((contract.REFERENCE_PATH, Path),), _encode_path, msg_to_path,
        lambda reference, msg: {"points": len(msg.poses)}),
    ReferenceKind.GOAL: KindWire(
        ReferenceKind.GOAL, PoseStamped, ((contract.GOAL_POSE, PoseStamped),), _encode_goal, msg_to_goal,
        lambda reference, msg: {}),
})
