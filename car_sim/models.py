"""Kinematic vehicle models (pure, no ROS).

State ``q = (x, y, theta, phi)``: rear-axle midpoint (m), heading (rad), steering angle (rad).
Inputs ``v1`` (driving velocity, m/s) and ``v2`` (steering velocity, rad/s), as in the chapter.

- ``rear_drive``: eq. (4), the default. ``v1`` is the rear-axle midpoint velocity.
- ``front_drive``: Sect. 2.2. ``v1`` is the front wheel velocity.
- ``unicycle``: eq. (1)-(2) with the steering angle kept as a fourth state; ``v1`` is the forward
  velocity and the heading rate is ``tan(phi) v1 / wheelbase`` as for the car, so a unicycle
  driven by the same commands turns like the car (the steering state is then a curvature set-point).
"""
from __future__ import annotations

import math
from typing import Callable

StateDerivative = Callable[[float, float, float, float, float, float, float], tuple[float, float, float, float]]


def rear_drive(x: float, y: float, theta: float, phi: float,
               v1: float, v2: float, wheelbase: float) -> tuple[float, float, float, float]:
    """Eq. (4): x' = cos(theta) v1, y' = sin(theta) v1, theta' = tan(phi)/l v1, phi' = v2."""
    return (math.cos(theta) * v1, math.sin(theta) * v1, math.tan(phi) / wheelbase * v1, v2)


def front_drive(x: float, y: float, theta: float, phi: float,
                v1: float, v2: float, wheelbase: float) -> tuple[float, float, float, float]:
    """Front-wheel drive (Sect. 2.2): x' = cos(theta)cos(phi) v1, theta' = sin(phi)/l v1."""
    c = math.cos(phi)
    return (math.cos(theta) * c * v1, math.sin(theta) * c * v1, math.sin(phi) / wheelbase * v1, v2)


def unicycle(x: float, y: float, theta: float, phi: float,
             v1: float, v2: float, wheelbase: float) -> tuple[float, float, float, float]:
    """Unicycle (1)-(2) with omega = tan(phi)/l v1, so the same drive_cmd interface applies."""
    return (math.cos(theta) * v1, math.sin(theta) * v1, math.tan(phi) / wheelbase * v1, v2)


MODELS: dict[str, StateDerivative] = {
    "rear_drive": rear_drive,
    "front_drive": front_drive,
    "unicycle": unicycle,
}


def get_model(name: str) -> StateDerivative:
    """The model function called ``name``; unknown names are refused with the known ones."""
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"model must be one of {sorted(MODELS)}, got {name!r}") from None
