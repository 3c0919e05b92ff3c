"""What a viewer draws of a run, as plain shapes in the ``odom`` frame (pure: no ROS).

The visualizer node (:mod:`car_control.nodes.visualizer_node`) turns these into
visualization_msgs/Marker, geometry_msgs/TransformStamped and nav_msgs/Path; the shapes are
computed here so they can be tested without ROS.

- :func:`car_shapes`: the car at rear-axle pose ``(x, y, theta)`` with steering angle ``phi``: the
  body (a box from ``-overhang`` behind the rear axle to ``l + overhang`` ahead of it) and four
  wheels, the two front ones turned by ``phi``. Proportions as the figures draw the car
  (:func:`car_tools.figures.car_outline`): width 0.5 l, overhang 0.2 l, wheel 0.25 l long.
- :func:`trailer_shapes`: the on-axle trailers a car tows (ns ``trailers``): for trailer i a body box
  over its axle, the axle with its two wheels, and the drawbar from the axle to the hitch (the
  previous axle's midpoint), at the axle positions of :mod:`car_common.trailer_geometry`.
- :func:`polyline_shape`: a reference path or trajectory as one line strip (at most
  ``max_points`` points, :func:`decimate_indices`).
- :func:`goal_shape`: the goal posture as an arrow; :func:`point_shape`: a sphere (the reference
  car's position now).
- :class:`DrivenPath`: the path driven so far, decimated by distance, in bounded memory.
- :class:`FrameClock`: which states to draw at a rate of sim time (one frame per period).

Lengths in m, angles in rad, colours RGBA in [0, 1], stamps integer ns of sim time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

CUBE, SPHERE, ARROW, LINE_STRIP = "cube", "sphere", "arrow", "line_strip"
Color = tuple[float, float, float, float]
BODY_COLOR: Color = (0.20, 0.45, 0.85, 0.6)
REAR_WHEEL_COLOR: Color = (0.1, 0.1, 0.1, 1.0)
FRONT_WHEEL_COLOR: Color = (0.85, 0.15, 0.15, 1.0)   # the steered wheels, red as in the figures
REFERENCE_COLOR: Color = (0.1, 0.7, 0.2, 1.0)
TRAILER_COLOR: Color = (0.55, 0.35, 0.75, 0.6)
DRAWBAR_COLOR: Color = (0.2, 0.2, 0.2, 1.0)
#: Shapes per trailer: body, axle, left wheel, right wheel, drawbar (ids 5 (i - 1) + 0..4).
TRAILER_SHAPES = 5
GOAL_COLOR: Color = (0.95, 0.6, 0.05, 1.0)


@dataclass(frozen=True)
class Shape:
    """One drawable: ``kind`` (cube, sphere, arrow, line_strip) at pose ``(x, y, z, yaw)`` in
    ``odom`` with ``scale`` (m: box sizes; arrow length, shaft and head width; line width in
    ``scale[0]``), ``color``, and for a line strip its ``points`` (x, y, z) in ``odom``. ``ns`` and
    ``id`` name it, so that a newer shape replaces the older one in a viewer."""

    ns: str
    id: int
    kind: str
    x: float
    y: float
    z: float
    yaw: float
    scale: tuple[float, float, float]
    color: Color
    points: tuple[tuple[float, float, float], ...] = ()


@dataclass(frozen=True)
class CarGeometry:
    """Sizes of the drawn car (m); :meth:`of_wheelbase` gives the figures' proportions."""

    wheelbase: float
    width: float
    overhang: float
    wheel_length: float
    wheel_width: float
    height: float

    @classmethod
    def of_wheelbase(cls, wheelbase: float) -> "CarGeometry":
        ell = float(wheelbase)
        if not (math.isfinite(ell) and ell > 0.0):
            raise ValueError(f"wheelbase must be finite and > 0 m, got {wheelbase!r}")
        return cls(ell, 0.5 * ell, 0.2 * ell, 0.25 * ell, 0.08 * ell, 0.15 * ell)


def _world(x: float, y: float, theta: float, px: float, py: float) -> tuple[float, float]:
    """Point ``(px, py)`` of the car's frame (rear axle, heading ``theta``) in ``odom``."""
    c, s = math.cos(theta), math.sin(theta)
    return x + c * px - s * py, y + s * px + c * py


def car_shapes(x: float, y: float, theta: float, phi: float, geometry: CarGeometry, ns: str = "car") -> list[Shape]:
    """Body (id 0), rear left/right wheels (1, 2), front left/right wheels (3, 4), steered by ``phi``."""
    g = geometry
    h = 0.5 * g.height
    bx, by = _world(x, y, theta, 0.5 * g.wheelbase, 0.0)
    shapes = [Shape(ns, 0, CUBE, bx, by, h, theta, (g.wheelbase + 2 * g.overhang, g.width, g.height), BODY_COLOR)]
    wheel = (g.wheel_length, g.wheel_width, 2 * h)
    for i, (px, py, yaw, color) in enumerate((
            (0.0, 0.5 * g.width, theta, REAR_WHEEL_COLOR), (0.0, -0.5 * g.width, theta, REAR_WHEEL_COLOR),
            (g.wheelbase, 0.5 * g.width, theta + phi, FRONT_WHEEL_COLOR),
            (g.wheelbase, -0.5 * g.width, theta + phi, FRONT_WHEEL_COLOR)), start=1):
        wx, wy = _world(x, y, theta, px, py)
        shapes.append(Shape(ns, i, CUBE, wx, wy, h, yaw, wheel, color))
    return shapes


def trailer_shapes(x: float, y: float, trailer_headings: Sequence[float], trailer_lengths: Sequence[float],
                   geometry: CarGeometry, ns: str = "trailers") -> list[Shape]:
    """The trailers behind the car at rear axle ``(x, y)``: trailer i (heading ``theta_i``, length
    ``d_i`` from the hitch to its axle, m) is a body box from 0.2 d_i behind its axle to 0.6 d_i
    ahead of it (as wide as the car), its axle (a thin box across) with two wheels, and the drawbar,
    a line from the front of the body to the hitch at the previous axle's midpoint."""
    from car_common.trailer_geometry import axle_positions

    g = geometry
    h = 0.5 * g.height
    points = axle_positions(x, y, trailer_headings, trailer_lengths)
    shapes: list[Shape] = []
    for i, (heading, length) in enumerate(zip(trailer_headings, trailer_lengths)):
        ax, ay = points[i + 1]
        base = TRAILER_SHAPES * i
        bx, by = _world(ax, ay, heading, 0.2 * length, 0.0)
        shapes.append(Shape(ns, base, CUBE, bx, by, h, heading, (0.8 * length, g.width, g.height), TRAILER_COLOR))
        shapes.append(Shape(ns, base + 1, CUBE, ax, ay, h, heading, (g.wheel_width, g.width, g.wheel_width),
                            DRAWBAR_COLOR))
        wheel = (g.wheel_length, g.wheel_width, 2 * h)
        for k, side in enumerate((0.5, -0.5), start=2):
            wx, wy = _world(ax, ay, heading, 0.0, side * g.width)
            shapes.append(Shape(ns, base + k, CUBE, wx, wy, h, heading, wheel, REAR_WHEEL_COLOR))
        fx, fy = _world(ax, ay, heading, 0.6 * length, 0.0)
        hx, hy = points[i]
        shapes.append(Shape(ns, base + 4, LINE_STRIP, 0.0, 0.0, 0.0, 0.0, (0.3 * g.wheel_width, 0.0, 0.0),
                            DRAWBAR_COLOR, ((fx, fy, h), (hx, hy, h))))
    return shapes


def decimate_indices(n: int, max_points: int) -> list[int]:
    """At most ``max_points`` (>= 2) indices of ``range(n)``, evenly spread, first and last kept."""
    if n <= 0:
        return []
    if n <= max_points:
        return list(range(n))
    if max_points < 2:
        raise ValueError(f"max_points must be >= 2, got {max_points}")
    step = (n - 1) / (max_points - 1)
    return sorted({min(n - 1, int(round(k * step))) for k in range(max_points)})


def polyline_shape(xs: Sequence[float], ys: Sequence[float], width: float, max_points: int = 1000,
                   ns: str = "reference", color: Color = REFERENCE_COLOR) -> Shape | None:
    """A line strip through the finite points of ``(xs, ys)`` (at most ``max_points``), or None
    when fewer than two are finite."""
    points = [(float(px), float(py)) for px, py in zip(xs, ys) if math.isfinite(px) and math.isfinite(py)]
    if len(points) < 2:
        return None
    kept = tuple((points[i][0], points[i][1], 0.0) for i in decimate_indices(len(points), max_points))
    return Shape(ns, 0, LINE_STRIP, 0.0, 0.0, 0.0, 0.0, (width, 0.0, 0.0), color, kept)


def goal_shape(x: float, y: float, theta: float, length: float, ns: str = "goal") -> Shape | None:
    """An arrow at ``(x, y)`` pointing along ``theta``, or None for a non-finite pose."""
    if not all(math.isfinite(v) for v in (x, y, theta)):
        return None
    return Shape(ns, 0, ARROW, x, y, 0.0, theta, (length, 0.1 * length, 0.1 * length), GOAL_COLOR)


def point_shape(x: float, y: float, diameter: float, ns: str = "reference_point",
                color: Color = REFERENCE_COLOR) -> Shape | None:
    """A sphere at ``(x, y)``, or None for a non-finite point."""
    if not (math.isfinite(x) and math.isfinite(y)):
        return None
    return Shape(ns, 0, SPHERE, x, y, 0.0, 0.0, (diameter, diameter, diameter), color)


@dataclass(frozen=True)
class PathPose:
    stamp_ns: int
    x: float
    y: float
    theta: float


class DrivenPath:
    """The path driven so far: a pose is kept when the car has moved ``spacing`` m (or turned
    ``turn`` rad) since the last kept one; beyond ``max_poses`` every other kept pose is dropped
    (the first and the newest stay), so memory is bounded whatever the run's length. A stamp
    lower than the last one (a new run) starts a new path."""

    def __init__(self, spacing: float, max_poses: int, turn: float = 0.1) -> None:
        if not (math.isfinite(spacing) and spacing >= 0.0):
            raise ValueError(f"spacing must be finite and >= 0 m, got {spacing!r}")
        if max_poses < 2:
            raise ValueError(f"max_poses must be >= 2, got {max_poses!r}")
        self.spacing, self.max_poses, self.turn = float(spacing), int(max_poses), float(turn)
        self.poses: list[PathPose] = []
        self.last: PathPose | None = None   # the newest pose seen (kept or not)

    def add(self, stamp_ns: int, x: float, y: float, theta: float) -> bool:
        """Take the state at ``stamp_ns``; True when it was kept. Non-finite poses are ignored."""
        if not all(math.isfinite(v) for v in (x, y, theta)):
            return False
        pose = PathPose(int(stamp_ns), float(x), float(y), float(theta))
        if self.last is not None and pose.stamp_ns < self.last.stamp_ns:
            self.poses = []
        self.last = pose
        if self.poses:
            ref = self.poses[-1]
            moved = math.hypot(pose.x - ref.x, pose.y - ref.y)
            turned = abs(math.remainder(pose.theta - ref.theta, 2 * math.pi))
            if moved < self.spacing and turned < self.turn:
                return False
        self.poses.append(pose)
        if len(self.poses) > self.max_poses:
            self.poses = self.poses[:-1:2] + [self.poses[-1]]
        return True

    def drawn(self) -> list[PathPose]:
        """The kept poses, and the newest pose seen when it was not kept (the path ends at the car)."""
        if self.last is not None and (not self.poses or self.poses[-1] != self.last):
            return [*self.poses, self.last]
        return list(self.poses)


class FrameClock:
    """One frame per ``period_ns`` of sim time: a state is drawn when its stamp has reached the
    next multiple of the period (the first state at once). A stamp lower than the last drawn
    (a new run) starts over."""

    def __init__(self, period_ns: int) -> None:
        if period_ns <= 0:
            raise ValueError(f"period_ns must be > 0, got {period_ns!r}")
        self.period_ns = int(period_ns)
        self.next_ns: int | None = None
        self.last_ns: int | None = None

    def due(self, stamp_ns: int) -> bool:
        """Whether the state at ``stamp_ns`` is drawn; if so it is counted as drawn."""
        if self.last_ns is not None and stamp_ns < self.last_ns:
            self.next_ns = None
        if self.next_ns is not None and stamp_ns < self.next_ns:
            return False
        self.last_ns = stamp_ns
        self.next_ns = (stamp_ns // self.period_ns + 1) * self.period_ns
        return True

    def drawn(self, stamp_ns: int) -> None:
        """Count the state at ``stamp_ns`` as drawn (a last frame drawn out of turn)."""
        self.last_ns = stamp_ns
        self.next_ns = (stamp_ns // self.period_ns + 1) * self.period_ns
