"""Each kind of reference built from a scenario's reference description (pure).

One data path for every run: the headless runner calls
:func:`car_control.reference.kinds.build_reference`, which checks the arguments and calls the
builder of the kind's row here; so do the ROS planner (to publish) and the controller (to rebuild
what it received), so both kinds of run see identical references.

- ``trajectory`` (:func:`build_trajectory`): the curve's flat output ``(x_d(t), y_d(t))`` sampled
  every ``sample_period`` over the run (:class:`car_control.reference.curve_trajectory.CurveTrajectory`:
  the table evaluated lazily in bounded chunks, so building it costs O(1) and holding it O(chunk)
  whatever the duration); the strategies turn it into the reference car state with (21)-(24).
- ``path`` (:func:`build_path_reference`): the same curve reduced to geometry, points ``(x, y)``
  taken along it (:class:`car_control.reference.path.SampledPath`), for path following in path
  coordinates (14)-(15). A path source (a "curve" with ``path_points()``, such as ``reeds_shepp``:
  the OMPL Reeds-Shepp plan from a start to a goal pose, :mod:`car_control.reference.reeds_shepp`)
  gives its own points, cusps included, and the path is a
  :class:`car_control.reference.path.PathSequence`.
- ``goal`` (:func:`build_goal`): a :class:`car_control.reference.types.Goal` (point
  stabilisation, Sect. 4).

The arguments are plain values (a :class:`ReferenceRequest`, no scenario object), so that
``car_control`` never imports ``car_tools``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from car_control.reference.types import Goal

#: Sim-time spacing of the curve samples that make a path's points, s. Fine enough for curvature
#: and its derivative at the chapter's speeds (~1 m/s: 1 cm between points).
PATH_SAMPLE_PERIOD = 0.01
#: Most points a path is built from (longer curves are sampled more coarsely).
PATH_MAX_POINTS = 5000

DIRECTIONS = ("forward", "backward")


@dataclass(frozen=True, kw_only=True)
class ReferenceRequest:
    """What a reference is built from, for a run over sim time ``[0, duration]`` (s).

    ``curve`` and ``params`` name the curve (:func:`car_control.curves.make_curve`); ``start_time``
    (s) is the sim time at which the curve's own time is 0 (trajectory only); ``direction``
    forward | backward (the sign of v in (21)); ``goal`` ``[x, y, theta]`` (m, m, rad) for kind
    goal; ``wheelbase`` l (m) for (23)-(24); ``sample_period`` (s) the trajectory's sample spacing.
    """

    wheelbase: float
    sample_period: float
    duration: float
    curve: str = ""
    params: Mapping[str, Any] = field(default_factory=dict)
    start_time: float = 0.0
    direction: str = "forward"
    goal: Sequence[float] = (0.0, 0.0, 0.0)


def check_request(request: ReferenceRequest) -> None:
    """The checks every kind shares (direction, wheelbase, sample period, duration)."""
    if request.direction not in DIRECTIONS:
        raise ValueError(f"reference.direction must be forward or backward, got {request.direction!r}")
    if not (math.isfinite(request.wheelbase) and request.wheelbase > 0):
        raise ValueError(f"wheelbase must be > 0 m, got {request.wheelbase!r}")
    if not (math.isfinite(request.sample_period) and request.sample_period > 0):
        raise ValueError(f"sample_period must be > 0 s, got {request.sample_period!r}")
    if not (math.isfinite(request.duration) and request.duration > 0):
        raise ValueError(f"duration must be > 0 s, got {request.duration!r}")


def build_goal(request: ReferenceRequest) -> Goal:
    """The goal pose of ``request.goal`` (3 finite numbers)."""
    values = tuple(float(v) for v in request.goal)
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"reference.goal must be 3 finite numbers [x, y, theta], got {request.goal!r}")
    return Goal(*values)


def curve_of(request: ReferenceRequest) -> Any:
    """The curve a trajectory or path follows (the table checks that one is named; the start time
    must be finite)."""
    if not math.isfinite(request.start_time):
        raise ValueError(f"reference.start_time must be finite, got {request.start_time!r}")
    from car_control.curves import make_curve  # imported here: goal runs need no curves

    return make_curve(request.curve, dict(request.params or {}), request.direction)


def build_trajectory(request: ReferenceRequest) -> Any:
    """The lazy table of the curve, covering the whole run: from the curve's start to the end of
    the run (at least one period); its nodes are computed in bounded chunks as they are sampled."""
    shape = curve_of(request)
    from car_control.reference.curve_trajectory import CurveTrajectory

    span = max(request.duration - float(request.start_time), request.sample_period)
    return CurveTrajectory(shape, float(request.start_time), span, request.sample_period, request.wheelbase)


def build_path_reference(request: ReferenceRequest) -> Any:
    """The path through the points of the curve over the run (:func:`build_path`)."""
    return build_path(curve_of(request), request.duration)


def path_points_of(request: ReferenceRequest) -> tuple[list[float], list[float]]:
    """The points :func:`build_path_reference` fits (what the planner puts on ``reference_path``)."""
    return path_points(curve_of(request), request.duration)



def _period(shape: Any, times: list[float], xs: list[float], ys: list[float]) -> float | None:
    """The first time the curve returns to its start point with its start velocity direction
    (a closed curve: circle, figure eight), refined by golden-section search; None if it does not."""
    p0 = shape.sample(times[0])
    n0 = math.hypot(p0.dx, p0.dy)
    if n0 == 0:
        return None
    chords = [math.hypot(xs[i + 1] - xs[i], ys[i + 1] - ys[i]) for i in range(len(xs) - 1)]
    spacing = sorted(chords)[len(chords) // 2]
    for i in range(3, len(xs)):
        if math.hypot(xs[i] - p0.x, ys[i] - p0.y) > 1.5 * spacing:
            continue
        p = shape.sample(times[i])
        n = math.hypot(p.dx, p.dy)
        if n == 0 or (p.dx * p0.dx + p.dy * p0.dy) / (n * n0) < 0.99:
            continue
        lo, hi = times[i - 1], times[min(i + 1, len(times) - 1)]

        def gap(t: float) -> float:
            q = shape.sample(t)
            return math.hypot(q.x - p0.x, q.y - p0.y)

        g = (math.sqrt(5.0) - 1.0) / 2.0
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        for _ in range(60):
            if gap(a) < gap(b):
                hi = b
            else:
                lo = a
            a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        period = 0.5 * (lo + hi)
        return period if gap(period) < 1e-6 * max(1.0, spacing) + 0.01 * spacing else None
    return None


def path_points(shape: Any, duration: float, sample_period: float = PATH_SAMPLE_PERIOD,
                max_points: int = PATH_MAX_POINTS) -> tuple[list[float], list[float]]:
    """Points ``(x, y)`` of ``shape`` (a curve with ``sample(t)``) at curve times from 0 over
    ``duration`` s (or the curve's own shorter ``duration``). A closed curve (circle, figure eight)
    is sampled over exactly one period so that the path closes on itself instead of overlapping."""
    if callable(getattr(shape, "path_points", None)):
        return shape.path_points()   # a path source (reeds_shepp): its own samples, cusps included
    span = min(float(duration), float(getattr(shape, "duration", math.inf)))
    count = max(3, min(int(math.ceil(span / sample_period)) + 1, max_points))
    times = [i * span / (count - 1) for i in range(count)]
    pts = [shape.sample(t) for t in times]
    xs = [p.x for p in pts]
    ys = [p.y for p in pts]
    period = _period(shape, times, xs, ys)
    if period is not None:
        count = max(3, int(round(period / (span / (count - 1)))) + 1)
        times = [i * period / (count - 1) for i in range(count)]
        pts = [shape.sample(t) for t in times]
        xs = [p.x for p in pts]
        ys = [p.y for p in pts]
    return xs, ys


def path_from_points(xs: Sequence[float], ys: Sequence[float]) -> Any:
    """The path a strategy follows through points ``(x, y)`` (m) in travel order: a
    :class:`car_control.reference.path.SampledPath`, or a
    :class:`car_control.reference.path.PathSequence` when the points reverse direction (cusp).
    The controller node rebuilds a received ``nav_msgs/Path`` with this very call, so the headless
    and ROS runs follow the same path object."""
    from car_control.reference.path import PathSequence, SampledPath, find_cusps

    if len(xs) < 3:
        raise ValueError(f"a path needs at least 3 distinct points, got {len(xs)}")
    if find_cusps(xs, ys):
        return PathSequence.from_points(xs, ys)
    return SampledPath.from_points(xs, ys)


def build_path(shape: Any, duration: float) -> Any:
    """The path through the points of ``shape`` over ``duration`` s (:func:`path_points`,
    :func:`path_from_points`)."""
    xs, ys = path_points(shape, duration)
    if len(xs) < 3:
        raise ValueError("reference: the curve does not move over the run, so it makes no path")
    return path_from_points(xs, ys)
