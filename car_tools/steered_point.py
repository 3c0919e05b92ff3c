"""The point a strategy steers onto its reference (:attr:`car_control.strategies.base.Strategy.steered_point`):
the rear axle, the front axle one wheelbase ahead (eq. (4)'s geometry), or, for a car towing
trailers, the midpoint of the last trailer's axle. Errors of runs and comparisons are taken there
(:mod:`car_tools.metrics`, :mod:`car_tools.compare`, :mod:`car_tools.report`)."""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

#: The last trailer's axle midpoint p_N (car_common.trailer_geometry), the flat output of a car towing N trailers.
LAST_TRAILER_AXLE = "last_trailer_axle"
#: The points a strategy may steer onto its reference (:attr:`Strategy.steered_point`).
STEERED_POINTS = ("rear_axle", "front_axle", LAST_TRAILER_AXLE)


def steered_xy(x: np.ndarray, y: np.ndarray, theta: np.ndarray, wheelbase: float, point: str
               ) -> tuple[np.ndarray, np.ndarray]:
    """The steered point of each row: the rear axle (x, y), or the front axle
    (x + l cos theta, y + l sin theta) (eq. (4)'s geometry, l the wheelbase, m). For
    ``last_trailer_axle`` the rows must already be the last axle's (:func:`at_last_axle`; a reference
    of such a run is the last axle's own): they are returned as they are."""
    if point == "front_axle":
        return x + wheelbase * np.cos(theta), y + wheelbase * np.sin(theta)
    if point in ("rear_axle", LAST_TRAILER_AXLE):
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    raise ValueError(f"steered point must be one of {', '.join(STEERED_POINTS)}, got {point!r}")


def trailer_count(arrays: Mapping[str, np.ndarray]) -> int:
    """N: how many ``theta_1..theta_N`` columns the run's arrays hold."""
    n = 0
    while f"theta_{n + 1}" in arrays:
        n += 1
    return n


def at_last_axle(arrays: Mapping[str, np.ndarray], trailers: Sequence[float]) -> dict[str, np.ndarray]:
    """``arrays`` with ``x, y, theta`` replaced by the last axle's ``x_N, y_N, theta_N``:
    ``p_i = p_{i-1} - d_i (cos theta_i, sin theta_i)`` (seed notes, "Car with N on-axle trailers";
    :func:`car_common.trailer_geometry.axle_positions`, vectorised), from the columns ``theta_1..theta_N``
    and the trailer lengths ``trailers`` (d_1..d_N, m). Other columns are kept (phi, v1, v2: the car's)."""
    n = len(trailers)
    if n == 0:
        raise ValueError("steered point last_trailer_axle needs a car towing trailers (vehicle.trailers)")
    missing = [f"theta_{i}" for i in range(1, n + 1) if f"theta_{i}" not in arrays]
    if missing:
        raise ValueError(f"steered point last_trailer_axle: the run has no column {', '.join(missing)} "
                         f"for its {n} trailers")
    x = np.asarray(arrays["x"], dtype=float)
    y = np.asarray(arrays["y"], dtype=float)
    for i, d in enumerate(trailers, start=1):
        heading = np.asarray(arrays[f"theta_{i}"], dtype=float)
        x = x - d * np.cos(heading)
        y = y - d * np.sin(heading)
    return {**arrays, "x": x, "y": y, "theta": np.asarray(arrays[f"theta_{n}"], dtype=float)}


def steered_point_of(strategy: str) -> str:
    """``Strategy.steered_point`` of a registered strategy (ValueError for an unknown one)."""
    from car_control.strategies import strategy_class

    point = getattr(strategy_class(strategy), "steered_point", "rear_axle")
    return point if point in STEERED_POINTS else "rear_axle"
