"""Path following of the last trailer by input scaling: Sect. 4.1.1, (57)-(59) on the (2, n) chained form.

A car towing N on-axle trailers is put in Sørdalen's (2, n) chained form, n = N + 4, in the path's
coordinates (:mod:`car_control.trailer_chained`): ``x1 = s`` the arc length of the last axle's
projection on the path, ``xn = d`` its signed lateral offset (left of the direction of travel
positive), ``x_{k-1} = L_g1 x_k / L_g1 x1``. Reordered as in (54), ``chi = (x1, xn, x_{n-1}, ..., x2)``;
with ``u1 = x1'`` given, the arc-length dynamics (57) of ``(chi2, ..., chin)`` is a chain of n - 1
integrators in s driven by ``u2/u1``. Eq. (59), ``u2 = u1 ubar2``, with
``ubar2 = -sign(u1)^(n-1) sum_{i=1}^{n-1} k_i sign(u1)^(i-1) chi_{i+1}``, i.e.::

    u2 = -|u1| sum_{i=1}^{n-1} k_i sign(u1)^(n+i-3) chi_{i+1}

(n = 4 is the car's ``-k1 |u1| chi2 - k2 u1 chi3 - k3 |u1| chi4``; n = 5, one trailer:
``-k1 u1 chi2 - k2 |u1| chi3 - k3 u1 chi4 - k4 |u1| chi5``), makes ``d`` obey, in the distance
``sigma`` travelled by the projection (``dsigma/dt = |u1|``),
``d^(n-1) + k_{n-1} d^(n-2) + ... + k_1 d = 0``: the poles of the arc-length dynamics are the roots of
``p^(n-1) + k_{n-1} p^(n-2) + ... + k_1``; here all of them at ``-pole`` (1/m of path):
``k_i = C(n-1, i-1) pole^(n-i)`` (:func:`car_control.chained_general.repeated_pole_gains`), the
car law's (alpha^3, 3 alpha^2, 3 alpha) for n = 4. Convergence is in distance travelled, at any
constant speed. ``u1 = path_speed`` (m/s): the desired speed of the last axle's projection along the
path, its sign the direction (negative: backwards along the path's sample order). The car's inputs
from :func:`car_control.trailer_chained.vehicle_inputs`.

Direction of travel: the chained closed loop above is the same linear system in sigma for either
sign of u1, and the chained state is the whole state (n = N + 4), so reversing (u1 < 0, the car
pushing the trailers) is stabilised by the same feedback: it is accepted, not refused. What makes
reversing dangerous is the open loop -- hitch angles grow unless corrected (jackknife) -- so the
feedback has to act all the time; the hitch-angle guard (``hitch_limit``) and the chained-domain
stop stay active. Measured (one trailer, the circle of ``trailer1_path_circle``, 30 s): forwards and
backwards both reach |d| < 1 mm after 13.6 s with a peak hitch angle of 0.38 rad (ideal vehicle);
with the realistic profile (steering limits and lag, command delay, odometry noise) both end about
2 cm off (2.3 cm RMS over the last 10 s forwards, the car's own law on its circle 1.9 cm).

Paths accepted (a path reference reaches a strategy as a sampled path,
:class:`car_control.reference.path.SampledPath`): a circle (every node within ``path_tolerance`` of the
least-squares circle through them; an open arc is followed as its whole circle,
:class:`~car_control.trailer_chained.CirclePathFrame`, counter-clockwise if the path's curvature is
positive) and a straight line (every node within ``path_tolerance`` of the line; followed as the
infinite line through its first node in the sample order, a
:class:`~car_control.trailer_chained.GoalFrame`). Any other path (varying curvature, cusps:
:class:`~car_control.reference.path.PathSequence`) is refused with a ValueError naming what is
accepted: the engine's output frames are those two.

Guards (reported in ``guard`` as the car's laws do; diagnostics say more):

- ``chained_domain``: the state is outside the chained form's domain in the path frame
  (:func:`car_control.trailer_chained.chained_problem` with ``chained_margin``: ``last_heading``
  |theta_N - path tangent| >= pi/2 - margin, ``hitch_<i>``, ``steering``, ``path_centre``; diagnostic
  ``chained_problem``): a stop;
- ``hitch_limit``: :class:`car_control.strategies._hitch.HitchGuard`, forward with the steering
  straightened until the hitches are back below the limit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from car_common.trailer_geometry import last_axle
from car_control.chained_general import repeated_pole_gains
from car_control.reference.kinds import ReferenceKind
from car_control.reference.path import SampledPath
from car_control.strategies._hitch import HitchGuard, chained_or_stop, hitch_limit_gain
from car_control.strategies.base import Strategy, StrategyOutput, TrailerState, gain
from car_control.trailer_chained import (
    CirclePathFrame,
    GoalFrame,
    vehicle_inputs,
)


@dataclass(frozen=True)
class TrailerInputScalingGains:
    path_speed: float = gain(1.0, "u1: desired speed of the last axle's projection along the path, m/s "
                             "(negative: backwards along it, the car reversing)", nonzero=True, unit="m/s")
    pole: float = gain(1.0, "all n - 1 poles of the arc-length dynamics (57) at -pole, 1/m of path "
                       "(k_i = C(n-1, i-1) pole^(n-i))", minimum=0.0, exclusive_minimum=True, unit="1/m")
    path_tolerance: float = gain(1e-3, "largest distance of a path node from the fitted circle or line for the "
                                 "path to be followed as that circle or line, m", minimum=0.0,
                                 exclusive_minimum=True, unit="m")
    hitch_limit: float = hitch_limit_gain()
    chained_margin: float = gain(0.05, "margin of the chained form's domain: a stop (guard chained_domain) when "
                                 "|theta_N - path tangent|, some |beta_i| or |phi| >= pi/2 - margin, rad",
                                 minimum=0.0, maximum=0.5, exclusive_minimum=True, unit="rad")


@dataclass(frozen=True)
class PathShape:
    """What a sampled path was recognised as: ``kind`` circle (cx, cy, radius m, direction +-1) or
    line (x0, y0 m, heading rad)."""

    kind: str
    a: float
    b: float
    c: float
    direction: int = 1


def recognise_path(path: Any, tolerance: float) -> PathShape:
    """The circle or straight line ``path`` (a :class:`SampledPath`) is, within ``tolerance`` (m);
    ValueError for anything else."""
    accepted = ("trailer_input_scaling_path_following follows circle and straight-line paths only "
                "(the chained form's CirclePathFrame and GoalFrame)")
    if not isinstance(path, SampledPath):
        raise ValueError(f"{accepted}; got a {type(path).__name__} (a path with cusps is not one)")
    pts = np.column_stack([path.x, path.y])
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    normal = vt[-1]
    line_error = float(np.max(np.abs((pts - centre) @ normal)))
    if line_error <= tolerance:
        tangent = pts[-1] - pts[0]
        return PathShape("line", float(pts[0, 0]), float(pts[0, 1]), math.atan2(tangent[1], tangent[0]))
    # Kasa fit: x^2 + y^2 + D x + E y + F = 0, least squares
    a = np.column_stack([pts, np.ones(len(pts))])
    rhs = -(pts[:, 0] ** 2 + pts[:, 1] ** 2)
    (dd, ee, ff), *_ = np.linalg.lstsq(a, rhs, rcond=None)
    cx, cy = -dd / 2.0, -ee / 2.0
    r2 = cx * cx + cy * cy - ff
    if r2 > 0:
        radius = math.sqrt(r2)
        circle_error = float(np.max(np.abs(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - radius)))
        if circle_error <= tolerance:
            direction = 1 if float(np.mean(path.c)) > 0 else -1
            return PathShape("circle", float(cx), float(cy), radius, direction)
    else:
        circle_error = math.inf
    raise ValueError(f"{accepted}; this path is {line_error:.3g} m from a line and {circle_error:.3g} m from a "
                     f"circle at its worst node (path_tolerance {tolerance:g} m)")


class TrailerInputScalingPathFollowing(Strategy):
    """(58)-(59) on the (2, N + 4) chained form in path coordinates; u1 = path_speed."""

    name = "trailer_input_scaling_path_following"
    Gains = TrailerInputScalingGains
    _reference_kind = ReferenceKind.PATH
    accepted_curves = ("circle", "line")
    steered_point = "last_trailer_axle"
    uses_trailers = True

    def __init__(self, wheelbase: float, gains: Any = None, trailers: Sequence[float] = ()):
        super().__init__(wheelbase, gains, trailers)
        self.n = len(self.trailer_lengths) + 4
        #: k_1..k_{n-1} of (59): k_i multiplies chi_{i+1} (the (i-1)-th s-derivative of d)
        self.k = tuple(repeated_pole_gains(self.n - 1, self.gains.pole))
        self._shapes: dict[int, tuple[Any, PathShape | ValueError]] = {}

    def reset(self) -> None:
        self._hitch = HitchGuard(self.gains.hitch_limit)

    def frame(self, state: TrailerState, path: Any) -> CirclePathFrame | GoalFrame:
        """The output frame of ``path`` (recognised once per path object) near the state's last axle."""
        key = id(path)
        cached = self._shapes.get(key)
        if cached is None or cached[0] is not path:
            try:
                shape: PathShape | ValueError = recognise_path(path, self.gains.path_tolerance)
            except ValueError as exc:
                shape = exc
            self._shapes.clear()                  # only the latest path (references are re-published)
            cached = self._shapes[key] = (path, shape)
        shape = cached[1]
        if isinstance(shape, ValueError):
            raise ValueError(str(shape))
        if shape.kind == "line":
            return GoalFrame(shape.a, shape.b, shape.c)
        xn, yn, _ = last_axle(state, self.trailer_lengths)
        return CirclePathFrame(shape.a, shape.b, shape.c, shape.direction,
                               angle_near=math.atan2(yn - shape.b, xn - shape.a))

    def steering_input(self, u1: float, x: Sequence[float]) -> float:
        """(59) for the (2, n) chain: ``-|u1| sum_i k_i sign(u1)^(n+i-3) chi_{i+1}``, ``chi_{i+1} = x_{n+1-i}``."""
        n = self.n
        sgn = 1.0 if u1 >= 0 else -1.0
        total = 0.0
        for i in range(1, n):
            total += self.k[i - 1] * sgn ** ((n + i - 3) % 2) * x[n - i]
        return -abs(u1) * total

    def command(self, t: float, state: TrailerState, reference: Any) -> StrategyOutput:
        g = self.gains
        frame = self.frame(state, reference)
        point, stop = chained_or_stop(state, self.wheelbase, self.trailer_lengths, frame, g.chained_margin, self._hitch)
        if stop is not None:
            return stop
        x = point.z
        u1 = g.path_speed
        u2 = self.steering_input(u1, x)
        v1, v2 = vehicle_inputs(point, u1, u2)
        v1, v2, guard = self._hitch.apply(state, self.wheelbase, self.trailer_lengths, v1, v2)
        diagnostics: dict[str, float | str] = {"s": x[0], "d": x[-1], "u1": u1, "u2": u2,
                                               "frame": "circle" if isinstance(frame, CirclePathFrame) else "line"}
        diagnostics.update({f"chi{i + 1}": x[self.n - i] for i in range(1, self.n)})
        diagnostics["error_norm"] = math.sqrt(sum(v * v for v in x[1:]))
        return StrategyOutput(v1, v2, diagnostics, guard=guard)


STRATEGY = TrailerInputScalingPathFollowing
