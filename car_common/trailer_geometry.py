"""Geometry of a car towing N on-axle trailers (zero hooking), shared by simulator and controller (pure).

The seed notes' model (LaValle, Planning Algorithms, eq. 13.19; the chapter's conclusion, refs. [36],
[46]): trailer i (i = 1..N) of length ``d_i`` (m, hitch to axle) is hooked at the midpoint of the
previous axle (axle 0 = the car's rear axle). Its heading is ``theta_i`` (rad, absolute), the hitch
angle ``beta_i = theta_{i-1} - theta_i`` (``theta_0 = theta``), and its axle midpoint
``p_i = p_{i-1} - d_i (cos theta_i, sin theta_i)``.
"""
from __future__ import annotations

import math
from typing import Sequence


def hitch_angles(theta: float, trailer_headings: Sequence[float]) -> tuple[float, ...]:
    """``beta_i = theta_{i-1} - theta_i`` (rad) for i = 1..N, ``theta_0 = theta`` (not wrapped)."""
    previous = (theta, *trailer_headings[:-1])
    return tuple(a - b for a, b in zip(previous, trailer_headings))


def trailer_headings_from_hitches(theta: float, hitches: Sequence[float]) -> tuple[float, ...]:
    """The inverse of :func:`hitch_angles`: ``theta_i = theta_{i-1} - beta_i``."""
    out, previous = [], theta
    for beta in hitches:
        previous = previous - beta
        out.append(previous)
    return tuple(out)


def heading_rates(theta: float, phi: float, trailer_headings: Sequence[float], v1: float, wheelbase: float,
                  trailer_lengths: Sequence[float]) -> list[float]:
    """``[theta', theta_1', ..., theta_N']`` (rad/s) under drive speed ``v1`` (m/s): ``theta' = v1
    tan(phi)/l`` (eq. 4), ``theta_i' = (v1/d_i) prod_{j<i} cos(beta_j) sin(beta_i)`` (axle i-1 moves at
    ``v1 prod_{j<i} cos(beta_j)`` along its heading)."""
    rates = [v1 * math.tan(phi) / wheelbase]
    speed, previous = v1, theta
    for heading, length in zip(trailer_headings, trailer_lengths):
        beta = previous - heading
        rates.append(speed * math.sin(beta) / length)
        speed *= math.cos(beta)
        previous = heading
    return rates


def axle_positions(x: float, y: float, trailer_headings: Sequence[float],
                   trailer_lengths: Sequence[float]) -> list[tuple[float, float]]:
    """Axle midpoints ``[p_0, p_1, ..., p_N]`` (m): ``p_0 = (x, y)`` the car's rear axle,
    ``p_i = p_{i-1} - d_i (cos theta_i, sin theta_i)``."""
    if len(trailer_headings) != len(trailer_lengths):
        raise ValueError(f"{len(trailer_headings)} trailer headings for {len(trailer_lengths)} trailers")
    points = [(x, y)]
    for heading, length in zip(trailer_headings, trailer_lengths):
        px, py = points[-1]
        points.append((px - length * math.cos(heading), py - length * math.sin(heading)))
    return points


def last_axle(state: Sequence[float], trailer_lengths: Sequence[float]) -> tuple[float, float, float]:
    """``(x_N, y_N, theta_N)`` of the last axle for a state ``(x, y, theta, phi, theta_1..theta_N)``
    (the car's rear axle and heading when N = 0)."""
    headings = tuple(state[4:])
    px, py = axle_positions(state[0], state[1], headings, trailer_lengths)[-1]
    return px, py, (headings[-1] if headings else state[2])
