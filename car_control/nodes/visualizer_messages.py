"""The visualizer's messages from the pure shapes of :mod:`car_common.markers`: packing only.

Every header is filled: ``frame_id`` = ``odom`` and ``stamp`` = the sim time (ns) of the state
drawn; a Path's poses carry their own header (frame ``odom``, the stamp of the state each was
taken from).
"""
from __future__ import annotations

from typing import Iterable, Sequence

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PoseStamped, TransformStamped
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from car_common import contract
from car_common.frames import yaw_to_quaternion
from car_common.markers import ARROW, CUBE, LINE_STRIP, SPHERE, PathPose, Shape
from car_common.ros.codecs import ns_to_time

FRAME_ID = contract.ODOM_FRAME
MARKER_TYPES = {CUBE: Marker.CUBE, SPHERE: Marker.SPHERE, ARROW: Marker.ARROW, LINE_STRIP: Marker.LINE_STRIP}


def header(stamp_ns: int, frame_id: str = FRAME_ID) -> Header:
    return Header(stamp=ns_to_time(int(stamp_ns)), frame_id=frame_id)


def marker_of(shape: Shape, stamp_ns: int) -> Marker:
    """A Marker (action ADD, lifetime 0 = until replaced) of ``shape``."""
    m = Marker()
    m.header = header(stamp_ns)
    m.ns, m.id, m.type, m.action = shape.ns, int(shape.id), MARKER_TYPES[shape.kind], Marker.ADD
    m.pose.position.x, m.pose.position.y, m.pose.position.z = shape.x, shape.y, shape.z
    q = m.pose.orientation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(shape.yaw)
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.scale)
    m.color = ColorRGBA(r=shape.color[0], g=shape.color[1], b=shape.color[2], a=shape.color[3])
    m.lifetime = Duration(sec=0, nanosec=0)
    m.frame_locked = False
    m.points = [Point(x=px, y=py, z=pz) for px, py, pz in shape.points]
    return m


def marker_array(shapes: Iterable[Shape], stamp_ns: int) -> MarkerArray:
    return MarkerArray(markers=[marker_of(s, stamp_ns) for s in shapes])


def delete_marker(ns: str, stamp_ns: int, marker_id: int = 0) -> Marker:
    """A DELETE of the marker ``ns``/``marker_id`` (a reference or goal that is gone)."""
    m = Marker()
    m.header = header(stamp_ns)
    m.ns, m.id, m.action = ns, int(marker_id), Marker.DELETE
    m.pose.orientation.w = 1.0
    return m


def base_transform(stamp_ns: int, x: float, y: float, theta: float) -> TransformStamped:
    """``odom`` -> ``base_link`` (the rear-axle midpoint, heading ``theta``)."""
    t = TransformStamped()
    t.header = header(stamp_ns)
    t.child_frame_id = contract.BASE_FRAME
    t.transform.translation.x, t.transform.translation.y = float(x), float(y)
    q = t.transform.rotation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(theta)
    return t


def driven_path(stamp_ns: int, poses: Sequence[PathPose]) -> Path:
    """The driven path, stamped with the newest state; each pose with its own header."""
    msg = Path()
    msg.header = header(stamp_ns)
    out = []
    for p in poses:
        ps = PoseStamped()
        ps.header = header(p.stamp_ns)
        ps.pose.position.x, ps.pose.position.y = p.x, p.y
        q = ps.pose.orientation
        q.x, q.y, q.z, q.w = yaw_to_quaternion(p.theta)
        out.append(ps)
    msg.poses = out
    return msg
