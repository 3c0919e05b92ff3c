"""The point a strategy steers onto its reference (:attr:`car_control.strategies.base.Strategy.steered_point`):
the rear axle, or the front axle one wheelbase ahead (eq. (4)'s geometry). Errors of runs and
comparisons are taken there (:mod:`car_tools.metrics`, :mod:`car_tools.compare`)."""
from __future__ import annotations

import numpy as np

#: The points a strategy may steer onto its reference (:attr:`Strategy.steered_point`).
STEERED_POINTS = ("rear_axle", "front_axle")


def steered_xy(x: np.ndarray, y: np.ndarray, theta: np.ndarray, wheelbase: float, point: str
               ) -> tuple[np.ndarray, np.ndarray]:
    """The steered point of each row: the rear axle (x, y), or the front axle
    (x + l cos theta, y + l sin theta) (eq. (4)'s geometry, l the wheelbase, m)."""
    if point == "front_axle":
        return x + wheelbase * np.cos(theta), y + wheelbase * np.sin(theta)
    if point == "rear_axle":
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    raise ValueError(f"steered point must be one of {', '.join(STEERED_POINTS)}, got {point!r}")


def steered_point_of(strategy: str) -> str:
    """``Strategy.steered_point`` of a registered strategy (ValueError for an unknown one)."""
    from car_control.strategies import strategy_class

    point = getattr(strategy_class(strategy), "steered_point", "rear_axle")
    return point if point in STEERED_POINTS else "rear_axle"
