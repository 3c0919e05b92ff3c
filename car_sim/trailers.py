"""The kinematic model of a car towing N on-axle trailers, and its RK4 integration (pure).

State ``q = (x, y, theta, phi, theta_1, ..., theta_N)`` (m, m, rad, rad, rad...), inputs ``v1`` (m/s,
the car's rear-axle speed) and ``v2 = phi'`` (rad/s). The car obeys eq. (4); trailer i obeys
(seed notes, "Car with N on-axle trailers")

    ``theta_i' = (v1 / d_i) * prod_{j<i} cos(beta_j) * sin(beta_i)``,  ``beta_i = theta_{i-1} - theta_i``,

so axle i moves at ``v1 prod_{j<=i} cos(beta_j)`` along its heading. Geometry (axle positions, hitch
angles): :mod:`car_common.trailer_geometry`.
"""
from __future__ import annotations

import math
from typing import Sequence

from car_common.trailer_geometry import heading_rates

TrailerState = tuple[float, ...]


def trailer_dynamics(q: Sequence[float], v1: float, v2: float, wheelbase: float,
                     trailer_lengths: Sequence[float]) -> list[float]:
    """``q'`` for state ``q`` (length 4 + N) under inputs ``v1``, ``v2``."""
    theta = q[2]
    rates = heading_rates(theta, q[3], q[4:], v1, wheelbase, trailer_lengths)
    return [v1 * math.cos(theta), v1 * math.sin(theta), rates[0], v2, *rates[1:]]


def trailer_rk4(q: Sequence[float], v1: float, v2: float, wheelbase: float,
                trailer_lengths: Sequence[float], duration: float, substeps: int = 4) -> TrailerState:
    """Advance ``q`` by ``duration`` (s) with ``v1``, ``v2`` held, in ``substeps`` classical RK4 steps."""
    if len(q) != 4 + len(trailer_lengths):
        raise ValueError(f"state of length {len(q)} for {len(trailer_lengths)} trailers "
                         f"(expected {4 + len(trailer_lengths)})")
    h = duration / substeps
    state = list(q)
    for _ in range(substeps):
        k1 = trailer_dynamics(state, v1, v2, wheelbase, trailer_lengths)
        k2 = trailer_dynamics([a + 0.5 * h * b for a, b in zip(state, k1)], v1, v2, wheelbase, trailer_lengths)
        k3 = trailer_dynamics([a + 0.5 * h * b for a, b in zip(state, k2)], v1, v2, wheelbase, trailer_lengths)
        k4 = trailer_dynamics([a + h * b for a, b in zip(state, k3)], v1, v2, wheelbase, trailer_lengths)
        state = [a + h / 6.0 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(state, k1, k2, k3, k4)]
    return tuple(state)
