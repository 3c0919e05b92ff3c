"""From a steering angle to the chapter's steering input (pure, shared by the baselines).

The baselines (pure pursuit, Stanley, rear-wheel feedback, LQR, MPC) compute a steering ANGLE
delta; the car of eq. (4) takes a steering RATE v2 = phi'. A first-order servo

    v2 = k_phi (sat(delta) - phi),        sat(delta) = clip(delta, -phi_max, phi_max)

makes phi follow delta with time constant 1/k_phi (s). With k_phi = 20 1/s the lag (50 ms) is
short beside the path's time scales (a 3 m circle at 1 m/s turns in 19 s), so the servo does not
change what the baseline does; it is also what a real steering actuator does.
"""
from __future__ import annotations

import math

#: Default servo gain k_phi (1/s) and its docs, for the baselines' Gains.
SERVO_GAIN = 20.0
SERVO_GAIN_DOC = "steering servo gain k_phi: v2 = k_phi (delta - phi), 1/s"


def clip(value: float, limit: float) -> float:
    """``value`` clipped to [-limit, limit]."""
    return max(-limit, min(limit, value))


def steering_rate_to(target_angle: float, phi: float, servo_gain: float, max_angle: float) -> float:
    """v2 (rad/s) driving the steering angle ``phi`` (rad) towards ``target_angle`` (rad), clipped
    to ``max_angle`` (rad, below pi/2)."""
    return servo_gain * (clip(target_angle, max_angle) - phi)


def curvature_to_steering(curvature: float, wheelbase: float) -> float:
    """The steering angle (rad) of a path curvature ``curvature`` (1/m) for the rear-axle point of
    eq. (4): theta' = tan(phi) / l v1, so kappa = tan(phi) / l and phi = atan(l kappa)."""
    return math.atan(wheelbase * curvature)
