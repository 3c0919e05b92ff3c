"""Reeds-Shepp parking paths from OMPL, sampled into points with cusps (pure; ompl imported lazily).

A goal pose becomes the shortest path of a car that drives forwards and backwards with a minimum
turning radius ``r`` (Reeds and Shepp 1990, "Optimal paths for a car that goes both forwards and
backwards", Pacific J. Math. 145(2)): arcs of radius ``r`` and straight segments, with cusps where
the direction of travel reverses. OMPL's ``ompl.base.ReedsSheppStateSpace`` (the ``ompl`` package)
computes it: ``distance(a, b)`` is its length (m) and ``interpolate(a, b, f, out)`` the pose at the
fraction ``f`` of that length.

The car of the chapter (rear-axle midpoint, wheelbase ``l``, steering angle ``phi``) turns on a
circle of radius ``l / tan|phi|`` (kinematic model, eq. (1) of the chapter: theta' = v tan(phi) / l),
so a steering limit ``phi_max`` gives the smallest radius ``r = l / tan(phi_max)``
(:func:`turning_radius_from_steering`); a plan for a follower keeps :data:`STEERING_MARGIN` back.

:func:`plan` samples the path every ``spacing`` m of arc length, adds the exact cusp points (found
by the direction of travel, the sign of the chord along the heading, flipping, and refined to the
extremum of the motion along the heading there), and returns the points in travel order with the
travel direction of each chord. :func:`car_control.reference.builder.path_from_points` turns them
into the project's :class:`~car_control.reference.path.PathSequence` (split at those cusps).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

#: Default spacing of the samples along the path, m.
DEFAULT_SPACING = 0.01
#: Most samples a path is cut into (a longer path is sampled more coarsely).
MAX_SAMPLES = 20000


@dataclass(frozen=True)
class ReedsSheppPlan:
    """A sampled Reeds-Shepp path: poses ``(x, y, theta)`` (m, m, rad) at arc lengths ``s`` (m) in
    travel order, ``directions[i]`` (+1 forward, -1 backward) of the chord from sample i to i + 1,
    ``cusps`` the sample indices where the direction flips, ``length`` OMPL's distance (m)."""

    s: tuple[float, ...]
    x: tuple[float, ...]
    y: tuple[float, ...]
    theta: tuple[float, ...]
    directions: tuple[int, ...]
    cusps: tuple[int, ...]
    length: float
    turning_radius: float


#: Steering angle (rad) kept back from the limit when planning, for the follower's feedback: a path
#: whose arcs need the limit itself leaves no steering to correct errors with (park_reeds_shepp with
#: r = l / tan(0.6) ends 5 cm, 0.13 rad off with the steering pinned at the limit; with 0.1 rad kept
#: back, 1 mm).
STEERING_MARGIN = 0.1


def turning_radius_from_steering(wheelbase: float, max_steering: float, margin: float = 0.0) -> float:
    """Turning radius of the rear-axle midpoint at steering ``max_steering - margin``:
    ``l / tan(phi_max - margin)`` (m); with ``margin = 0`` the smallest radius the car can drive."""
    if not (math.isfinite(wheelbase) and wheelbase > 0):
        raise ValueError(f"wheelbase must be > 0 m, got {wheelbase!r}")
    if not (math.isfinite(max_steering) and 0 < max_steering < math.pi / 2):
        raise ValueError(f"max_steering must be in (0, pi/2) rad, got {max_steering!r}")
    if not (math.isfinite(margin) and 0 <= margin < max_steering):
        raise ValueError(f"margin must be in [0, max_steering) rad, got {margin!r}")
    return wheelbase / math.tan(max_steering - margin)


def _pose(values: Sequence[float], what: str) -> tuple[float, float, float]:
    try:
        pose = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be 3 finite numbers [x, y, theta], got {values!r}") from None
    if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
        raise ValueError(f"{what} must be 3 finite numbers [x, y, theta], got {values!r}")
    return pose  # type: ignore[return-value]


def _ompl_space(turning_radius: float):
    try:
        from ompl import base as ob  # imported here: the package imports without ompl
    except ImportError as exc:  # pragma: no cover - ompl is in requirements.txt
        raise ValueError(f"a Reeds-Shepp path needs the ompl package (pip install ompl): {exc}") from None
    return ob.ReedsSheppStateSpace(turning_radius)


def plan(start: Sequence[float], goal: Sequence[float], turning_radius: float,
         spacing: float = DEFAULT_SPACING) -> ReedsSheppPlan:
    """The shortest Reeds-Shepp path from ``start`` to ``goal`` (``[x, y, theta]``, m and rad) with
    turning radius ``turning_radius`` (m), sampled every ``spacing`` m (at most :data:`MAX_SAMPLES`
    samples), exact cusp points included. ValueError on bad input or when start equals goal."""
    a, b = _pose(start, "start"), _pose(goal, "goal")
    if not (math.isfinite(turning_radius) and turning_radius > 0):
        raise ValueError(f"turning_radius must be > 0 m, got {turning_radius!r}")
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be > 0 m, got {spacing!r}")
    space = _ompl_space(turning_radius)
    s1, s2, out = space.allocState(), space.allocState(), space.allocState()
    for state, (x, y, th) in ((s1, a), (s2, b)):
        state.setX(x)
        state.setY(y)
        state.setYaw(th)
    length = float(space.distance(s1, s2))
    if not (math.isfinite(length) and length > 0):
        raise ValueError(f"no Reeds-Shepp path from {list(a)} to {list(b)} (length {length!r})")

    def at(f: float) -> tuple[float, float, float]:
        space.interpolate(s1, s2, min(max(f, 0.0), 1.0), out)
        return out.getX(), out.getY(), out.getYaw()

    count = max(3, min(int(math.ceil(length / spacing)) + 1, MAX_SAMPLES))
    fractions = [i / (count - 1) for i in range(count)]
    poses = [at(f) for f in fractions]

    def chord_sign(p: tuple[float, float, float], q: tuple[float, float, float]) -> int:
        return 1 if (q[0] - p[0]) * math.cos(p[2]) + (q[1] - p[1]) * math.sin(p[2]) >= 0 else -1

    signs = [chord_sign(p, q) for p, q in zip(poses, poses[1:])]
    # Cusps: insert the exact point where the motion along the heading turns back.
    fs, ps = [fractions[0]], [poses[0]]
    for i in range(1, count):
        if i < count - 1 and signs[i] != signs[i - 1]:
            lo, hi = fractions[i - 1], fractions[i + 1]
            ref = poses[i]
            heading = (math.cos(ref[2]), math.sin(ref[2]))
            sense = signs[i - 1]

            def along(f: float) -> float:
                x, y, _ = at(f)
                return sense * ((x - ref[0]) * heading[0] + (y - ref[1]) * heading[1])

            g = (math.sqrt(5.0) - 1.0) / 2.0
            for _ in range(80):
                c, d = hi - g * (hi - lo), lo + g * (hi - lo)
                if along(c) > along(d):
                    hi = d
                else:
                    lo = c
            f_cusp = 0.5 * (lo + hi)
            if fs[-1] < f_cusp < fractions[i + 1]:
                if abs(f_cusp - fractions[i]) * length < 0.25 * length / (count - 1):
                    fs.append(f_cusp)   # the cusp replaces the sample next to it
                    ps.append(at(f_cusp))
                    continue
                if f_cusp < fractions[i]:
                    fs.append(f_cusp)
                    ps.append(at(f_cusp))
                    fs.append(fractions[i])
                    ps.append(poses[i])
                else:
                    fs.append(fractions[i])
                    ps.append(poses[i])
                    fs.append(f_cusp)
                    ps.append(at(f_cusp))
                continue
        fs.append(fractions[i])
        ps.append(poses[i])
    ps[-1] = at(1.0)
    signs = [chord_sign(p, q) for p, q in zip(ps, ps[1:])]
    cusps = tuple(i for i in range(1, len(ps) - 1) if signs[i] != signs[i - 1])
    return ReedsSheppPlan(s=tuple(f * length for f in fs), x=tuple(p[0] for p in ps), y=tuple(p[1] for p in ps),
                          theta=tuple(p[2] for p in ps), directions=tuple(signs), cusps=cusps, length=length,
                          turning_radius=float(turning_radius))


def distance(start: Sequence[float], goal: Sequence[float], turning_radius: float) -> float:
    """OMPL's Reeds-Shepp distance (the path's length, m) from ``start`` to ``goal``."""
    a, b = _pose(start, "start"), _pose(goal, "goal")
    space = _ompl_space(turning_radius)
    s1, s2 = space.allocState(), space.allocState()
    for state, (x, y, th) in ((s1, a), (s2, b)):
        state.setX(x)
        state.setY(y)
        state.setYaw(th)
    return float(space.distance(s1, s2))
