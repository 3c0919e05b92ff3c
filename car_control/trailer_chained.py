"""Sørdalen's chained form of a car towing N on-axle trailers, by a numeric recursion (pure).

Seed notes, "Car with N on-axle trailers" (chapter's conclusion, ref. [46]): with ``n = N + 4``,

    ``z_1 = x_N``, ``z_n = y_N``, ``z_{k-1} = (L_g1 z_k) / (L_g1 x_N)`` (k = n..3),
    ``u_1 = z_1' = (L_g1 z_1) v1``, ``u_2 = z_2' = (L_g1 z_2) v1 + (L_g2 z_2) v2``,

where ``(x_N, y_N)`` is the last axle's midpoint in an output frame (:class:`GoalFrame`: the goal's
axes; :class:`CirclePathFrame`: arc length and lateral offset of a circle), ``g1`` the drive vector
field (v1 = 1, v2 = 0) and ``g2 = d/dphi``. Then ``z_k' = z_{k-1} u_1`` (k = 3..n): the (2,n) chained
form (7). N = 0 gives the chapter's (8)-(9): ``z = (x, tan(phi)/(l cos^3 theta), tan theta, y)``.

How it is computed (no symbolic expressions): along the flow of ``g1`` from the state, ``phi`` is
constant, ``theta(t) = theta + t tan(phi)/l``, and the trailer headings follow the model's ODE
(:mod:`car_sim.trailers`); their Taylor series in ``t`` come from Picard iteration on truncated series
(:mod:`car_control.series`, one exact order per iteration), and so does the last axle's
``p_N' = (prod_j cos beta_j) (cos theta_N, sin theta_N)``. The frame maps ``p_N(t)`` to
``(z1(t), zn(t))``. Since ``L_g1 f`` is ``d/dt f`` along that flow, ``z_{n-j}`` is the j-th
derivative of ``zn`` with respect to ``z1`` at ``t = 0`` (series division
``q_{j+1} = q_j' / z1'``), ``L_g1 z_1 = z1'(0)`` and ``L_g1 z_2 = q_{n-1}(0) z1'(0)``.
``z_3..z_n`` do not depend on ``phi`` and ``g1`` depends on it only through ``theta' = tan(phi)/l``,
so ``z_2`` is affine in ``kappa = tan(phi)/l``: ``L_g2 z_2 = (z_2|kappa=1 - z_2|kappa=0) / (l cos^2 phi)``.

Domain (seed notes): ``|theta_N - frame heading| < pi/2``, ``|beta_i| < pi/2``, ``|phi| < pi/2``
(and, for the circle frame, the axle away from the centre); :func:`chained_problem` names the first
violated condition, :func:`chained_point` raises :class:`ChainedDomainError` outside it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Sequence

from car_common.frames import wrap_angle_atan2
from car_common.trailer_geometry import last_axle
from car_control.series import Series, atan2, sin_cos, sqrt


class ChainedDomainError(ValueError):
    """The state is outside the domain of the chained form (the message names the condition)."""


class OutputFrame(Protocol):
    """Maps the last axle's position (as truncated Taylor series in t along the flow of g1) to (z1, zn)."""

    def coordinates(self, px: Series, py: Series) -> tuple[Series, Series]: ...

    def heading_at(self, x: float, y: float) -> float:
        """The frame's z1 direction (rad) at the point (x, y) (m)."""
        ...

    def problem(self, x: float, y: float, margin: float) -> str:
        """'' or the frame's own violated condition at (x, y)."""
        ...


@dataclass(frozen=True)
class GoalFrame:
    """``z1`` = along the goal heading, ``zn`` = to its left (m), from the goal point ``(x0, y0)``:
    ``z1 = cos(h) (x - x0) + sin(h) (y - y0)``, ``zn = -sin(h) (x - x0) + cos(h) (y - y0)``."""

    x0: float = 0.0
    y0: float = 0.0
    heading: float = 0.0

    def coordinates(self, px: Series, py: Series) -> tuple[Series, Series]:
        c, s = math.cos(self.heading), math.sin(self.heading)
        dx, dy = px - self.x0, py - self.y0
        return dx * c + dy * s, dy * c - dx * s

    def point(self, x: float, y: float) -> tuple[float, float]:
        """``(z1, zn)`` of a point (m)."""
        c, s = math.cos(self.heading), math.sin(self.heading)
        dx, dy = x - self.x0, y - self.y0
        return dx * c + dy * s, dy * c - dx * s

    def heading_at(self, x: float, y: float) -> float:
        return self.heading

    def problem(self, x: float, y: float, margin: float) -> str:
        return ""


@dataclass(frozen=True)
class CirclePathFrame:
    """Path coordinates of the circle of centre ``(cx, cy)`` and ``radius`` (m), travelled
    counter-clockwise for ``direction = +1``, clockwise for ``-1``:

    - ``z1 = s = direction * radius * a`` (m), ``a = atan2(y - cy, x - cx)`` the angle around the
      centre, unwrapped to within pi of ``angle_near`` (rad; keep it near the current angle);
    - ``zn = d = direction * (radius - |p - c|)`` (m): left of the direction of travel positive
      (inside the circle when counter-clockwise, outside when clockwise).

    The frame heading at a point is the direction of travel, ``a + direction pi/2``. Undefined at the
    centre: condition ``path_centre`` when ``|p - c| <= margin * radius`` (the same ``margin`` number
    as the angles' margin in rad, here as a fraction of the radius: ``chained_margin`` 0.05 keeps the
    axle 5 % of the radius away from the centre).
    """

    cx: float
    cy: float
    radius: float
    direction: int = 1
    angle_near: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"radius must be > 0 m, got {self.radius!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")

    def angle(self, x: float, y: float) -> float:
        """The unwrapped angle ``a`` (rad) of ``(x, y)`` around the centre."""
        a = math.atan2(y - self.cy, x - self.cx)
        return a + 2.0 * math.pi * round((self.angle_near - a) / (2.0 * math.pi))

    def coordinates(self, px: Series, py: Series) -> tuple[Series, Series]:
        rx, ry = px - self.cx, py - self.cy
        a = atan2(ry, rx, near=self.angle_near)
        r = sqrt(rx * rx + ry * ry)
        return a * (self.direction * self.radius), (self.radius - r) * self.direction

    def point(self, x: float, y: float) -> tuple[float, float]:
        """``(s, d)`` of a point (m)."""
        r = math.hypot(x - self.cx, y - self.cy)
        return self.direction * self.radius * self.angle(x, y), self.direction * (self.radius - r)

    def heading_at(self, x: float, y: float) -> float:
        return math.atan2(y - self.cy, x - self.cx) + self.direction * 0.5 * math.pi

    def problem(self, x: float, y: float, margin: float) -> str:
        return "path_centre" if math.hypot(x - self.cx, y - self.cy) <= margin * self.radius else ""


@dataclass(frozen=True)
class ChainedPoint:
    """The chained coordinates of a state and what turns vehicle inputs into chained inputs."""

    z: tuple[float, ...]   # z_1..z_n, n = N + 4 (Sørdalen; N = 0 gives the chapter's (8))
    drive_gain: float      # L_g1 z_1:  u1 = drive_gain * v1
    z2_drift: float        # L_g1 z_2
    z2_steer: float        # L_g2 z_2 = dz_2/dphi:  u2 = z2_drift * v1 + z2_steer * v2


def chained_order(trailer_lengths: Sequence[float]) -> int:
    """``n = N + 4``."""
    return len(trailer_lengths) + 4


def flow_series(state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float],
                curvature: float, order: int) -> tuple[Series, Series, list[Series]]:
    """Along the flow of g1 (v1 = 1, v2 = 0) from ``state`` but with ``theta' = curvature`` (1/m):
    the last axle's ``(x_N(t), y_N(t))`` and the headings ``[theta(t), theta_1(t), ..., theta_N(t)]``
    as series with ``order`` exact coefficients (Picard iteration of the trailers' ODE)."""
    theta = Series.linear(state[2], curvature, order)
    initial = [float(v) for v in state[4:]]
    headings = [Series.constant(v, order) for v in initial]
    speed = Series.constant(1.0, order)
    for _ in range(max(order - 1, 1)):
        previous = theta
        speed = Series.constant(1.0, order)
        for i, length in enumerate(trailer_lengths):
            s, c = sin_cos(previous - headings[i])
            rate = speed * s / length
            speed = speed * c
            headings[i] = rate.truncated(order - 1).integral(initial[i])
            previous = headings[i]
    last = headings[-1] if headings else theta
    s, c = sin_cos(last)
    xn, yn, _ = last_axle(state, trailer_lengths)
    px = (speed * c).truncated(order - 1).integral(xn)
    py = (speed * s).truncated(order - 1).integral(yn)
    return px, py, [theta, *headings]


def _z_series(state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float],
              frame: OutputFrame, curvature: float, count: int) -> tuple[list[float], float, float]:
    """``[q_0(0), ..., q_{count-1}(0)]`` (``q_j = d^j zn / dz1^j``), ``z1(0)`` and ``z1'(0)``."""
    px, py, _ = flow_series(state, wheelbase, trailer_lengths, curvature, count + 1)
    z1, zn = frame.coordinates(px, py)
    dz1 = z1.derivative()
    q = zn
    values = [q[0]]
    for _ in range(count - 1):
        q = q.derivative() / dz1
        values.append(q[0])
    return values, z1[0], dz1[0]


def chained_problem(state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float],
                    frame: OutputFrame, margin: float) -> str:
    """'' or the first violated condition of the chained form's domain, with ``margin`` (rad):
    ``last_heading`` (``|theta_N - frame heading| >= pi/2 - margin``), ``hitch_<i>``
    (``|beta_i| >= pi/2 - margin``), ``steering`` (``|phi| >= pi/2 - margin``), or the frame's own
    (``path_centre`` for :class:`CirclePathFrame`), or ``non_finite`` for a state with a NaN or inf."""
    if len(state) != 4 + len(trailer_lengths):
        raise ValueError(f"state of length {len(state)} for {len(trailer_lengths)} trailers "
                         f"(expected {4 + len(trailer_lengths)})")
    if not all(math.isfinite(v) for v in state):
        return "non_finite"
    limit = 0.5 * math.pi - margin
    xn, yn, theta_n = last_axle(state, trailer_lengths)
    frame_problem = frame.problem(xn, yn, margin)
    if frame_problem:
        return frame_problem
    if abs(wrap_angle_atan2(theta_n - frame.heading_at(xn, yn))) >= limit:
        return "last_heading"
    previous = state[2]
    for i, heading in enumerate(state[4:], start=1):
        if abs(wrap_angle_atan2(previous - heading)) >= limit:
            return f"hitch_{i}"
        previous = heading
    if abs(state[3]) >= limit:
        return "steering"
    return ""


def chained_point(state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float],
                  frame: OutputFrame) -> ChainedPoint:
    """The chained coordinates ``z_1..z_n`` of ``state`` = (x, y, theta, phi, theta_1..theta_N) in
    ``frame``, with ``L_g1 z_1``, ``L_g1 z_2`` and ``L_g2 z_2``. Raises :class:`ChainedDomainError`
    outside the domain (see :func:`chained_problem`)."""
    if not (math.isfinite(wheelbase) and wheelbase > 0):
        raise ValueError(f"wheelbase must be > 0 m, got {wheelbase!r}")
    problem = chained_problem(state, wheelbase, trailer_lengths, frame, 0.0)
    if problem:
        raise ChainedDomainError(f"state outside the chained form's domain: {problem}")
    n = chained_order(trailer_lengths)
    phi = state[3]
    q, z1, gain = _z_series(state, wheelbase, trailer_lengths, frame, math.tan(phi) / wheelbase, n)
    z = (z1, *reversed(q[:n - 1]))              # z_1, z_2 = q_{n-2}, ..., z_n = q_0
    drift = q[n - 1] * gain                     # L_g1 z_2 = (d z_2 / d z1) z1'
    q0, _, _ = _z_series(state, wheelbase, trailer_lengths, frame, 0.0, n - 1)
    q1, _, _ = _z_series(state, wheelbase, trailer_lengths, frame, 1.0, n - 1)
    steer = (q1[n - 2] - q0[n - 2]) / (wheelbase * math.cos(phi) ** 2)
    point = ChainedPoint(tuple(float(v) for v in z), float(gain), float(drift), float(steer))
    if not all(math.isfinite(v) for v in (*point.z, point.drive_gain, point.z2_drift, point.z2_steer)) \
            or point.drive_gain == 0.0 or point.z2_steer == 0.0:
        raise ChainedDomainError("chained form not finite at this state (too close to a singularity)")
    return point


def chained_inputs(point: ChainedPoint, v1: float, v2: float) -> tuple[float, float]:
    """``(u1, u2) = (L_g1 z_1 v1, L_g1 z_2 v1 + L_g2 z_2 v2)``; N = 0: the inverse of (9)."""
    return point.drive_gain * v1, point.z2_drift * v1 + point.z2_steer * v2


def vehicle_inputs(point: ChainedPoint, u1: float, u2: float) -> tuple[float, float]:
    """The inverse of :func:`chained_inputs`: ``v1 = u1 / L_g1 z_1``,
    ``v2 = (u2 - L_g1 z_2 v1) / L_g2 z_2``; N = 0: eq. (9)."""
    v1 = u1 / point.drive_gain
    return v1, (u2 - point.z2_drift * v1) / point.z2_steer
