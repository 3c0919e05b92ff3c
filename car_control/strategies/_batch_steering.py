"""Elementwise twins of :mod:`car_control.strategies._steering` for the batch laws (pure, numpy).

Same formulas, same operation order as the scalar helpers, over arrays of runs: the first-order
servo ``v2 = k_phi (sat(delta) - phi)`` with ``sat(delta) = clip(delta, -phi_max, phi_max)``, and
the rear-axle steering angle of a curvature of eq. (4), ``phi = atan(l kappa)``.
"""
from __future__ import annotations

import numpy as np


def clip(value: np.ndarray, limit: float) -> np.ndarray:
    """:func:`car_control.strategies._steering.clip` elementwise: ``max(-limit, min(limit, value))``."""
    return np.maximum(-limit, np.minimum(limit, value))


def steering_rate_to(target_angle: np.ndarray, phi: np.ndarray, servo_gain: float, max_angle: float
                     ) -> np.ndarray:
    """:func:`car_control.strategies._steering.steering_rate_to` elementwise: v2 (rad/s) driving
    ``phi`` (rad) towards ``target_angle`` (rad) clipped to ``max_angle`` (rad)."""
    return servo_gain * (clip(target_angle, max_angle) - phi)


def curvature_to_steering(curvature: np.ndarray, wheelbase: float) -> np.ndarray:
    """:func:`car_control.strategies._steering.curvature_to_steering` elementwise: atan(l kappa)
    (rad) for the curvature ``curvature`` (1/m) of the rear axle in eq. (4)."""
    return np.arctan(wheelbase * curvature)


def guarded_margin(margin: np.ndarray, min_margin: float) -> tuple[np.ndarray, np.ndarray]:
    """``1 - kappa e`` pushed to at least ``min_margin`` in magnitude, keeping its sign (0 -> +),
    as the scalar laws do (``math.copysign(min_margin, margin) if margin != 0 else min_margin``);
    returns (margin, the rows clamped: guard ``curvature_centre``)."""
    small = np.abs(margin) < min_margin
    clamped = np.where(margin != 0, np.copysign(min_margin, margin), min_margin)
    return np.where(small, clamped, margin), small
