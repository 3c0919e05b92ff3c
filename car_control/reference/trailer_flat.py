"""Flatness reference of a car towing N on-axle trailers: (21)-(24) generalised (pure).

The last axle's midpoint ``p_N = (x_N, y_N)`` is a flat output (chapter's conclusion, ref. [36];
seed notes, "Car with N on-axle trailers"): from its trajectory and time derivatives up to order
``N + 3`` every state and input follows, one axle after another, as truncated Taylor series in time
(:mod:`car_control.series`):

- ``theta_i = atan2(s y_i', s x_i')`` (``s`` = +1 forward, -1 backward: (22) with the sign of (21)),
- ``p_{i-1} = p_i + d_i (cos theta_i, sin theta_i)`` (i = N..1; ``p_0 = (x, y)`` the car's rear axle),
- then the car's (21)-(24): ``theta = atan2(s y', s x')``, ``v1 = s |p_0'|``,
  ``phi = atan(l theta' / v1)``, ``v2 = phi'``.

Each step uses one derivative more: the derivatives of ``p_N`` up to order ``N + 3`` give ``v2``.
For N = 0 this is :func:`car_control.reference.flat_output.car_reference`.
"""
from __future__ import annotations

from typing import NamedTuple, Sequence

from car_control.series import Series, atan, atan2, sin_cos, sqrt


class TrailerReference(NamedTuple):
    """Reference state ``(x, y, theta, phi, theta_1..theta_N)`` and inputs ``(v1, v2)``."""

    state: tuple[float, ...]
    v1: float
    v2: float


def trailer_reference(xs: Sequence[float], ys: Sequence[float], direction: int, wheelbase: float,
                      trailer_lengths: Sequence[float]) -> TrailerReference:
    """The reference of the car with trailers whose last axle has derivatives ``xs = [x_N, x_N', ...]``,
    ``ys`` (at least ``N + 4`` each: up to order N + 3), driving forward (``direction = +1``) or
    backward (-1). ValueError where an axle's speed is zero (the headings are then undefined)."""
    n_trailers = len(trailer_lengths)
    need = n_trailers + 4
    if len(xs) < need or len(ys) < need:
        raise ValueError(f"{n_trailers} trailers need the last axle's derivatives up to order {need - 1}, "
                         f"got {min(len(xs), len(ys)) - 1}")
    s = 1.0 if direction >= 0 else -1.0
    px, py = Series.from_derivatives(xs[:need]), Series.from_derivatives(ys[:need])
    headings: list[float] = []
    near = None
    for i in range(n_trailers, 0, -1):
        heading = _heading(px, py, s, near, f"trailer {i}'s axle")
        sn, cs = sin_cos(heading)
        length = trailer_lengths[i - 1]
        m = len(heading)
        px, py = px.truncated(m) + cs * length, py.truncated(m) + sn * length
        headings.insert(0, heading[0])
        near = heading[0]
    theta = _heading(px, py, s, near, "the car's rear axle")
    dx, dy = px.derivative(), py.derivative()
    v = sqrt(dx * dx + dy * dy) * s                                   # (21)
    m = len(theta) - 1
    phi = atan(theta.derivative() * wheelbase / v.truncated(m))      # (23): tan(phi) = l theta' / v
    v2 = phi.derivative()[0]                                         # (24)
    return TrailerReference((px[0], py[0], theta[0], phi[0], *headings), v[0], v2)


def _heading(px: Series, py: Series, s: float, near: float | None, what: str) -> Series:
    """``atan2(s y', s x')`` as a series, its constant term within pi of ``near``."""
    dx, dy = px.derivative(), py.derivative()
    if dx[0] == 0.0 and dy[0] == 0.0:
        raise ValueError(f"zero velocity of {what}: the reference heading is undefined")
    return atan2(dy * s, dx * s, near=near)
