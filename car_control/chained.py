"""Chained form of the car-like robot, (2,4) case: eqs. (8)-(9) of the chapter (pure).

Defined only for |theta| < pi/2 (mod pi): ``cos(theta)`` appears in denominators. Callers that may
reach theta = +-pi/2 must guard with :func:`chained_singularity_margin`.
"""
from __future__ import annotations

import math

ChainedState = tuple[float, float, float, float]


def chained_singularity_margin(theta: float) -> float:
    """|cos(theta)|: 0 at the chained-form singularity theta = +-pi/2."""
    return abs(math.cos(theta))


def to_chained(x: float, y: float, theta: float, phi: float, wheelbase: float) -> ChainedState:
    """Eq. (8): x1 = x, x2 = tan(phi)/(l cos^3 theta), x3 = tan(theta), x4 = y."""
    c = math.cos(theta)
    return (x, math.tan(phi) / (wheelbase * c * c * c), math.tan(theta), y)


def from_chained(x1: float, x2: float, x3: float, x4: float, wheelbase: float
                 ) -> tuple[float, float, float, float]:
    """Inverse of eq. (8): theta = atan(x3), phi = atan(l x2 cos^3 theta); theta in (-pi/2, pi/2)."""
    theta = math.atan(x3)
    c = math.cos(theta)
    return (x1, x4, theta, math.atan(wheelbase * x2 * c * c * c))


def chained_inputs_to_car(u1: float, u2: float, theta: float, phi: float, wheelbase: float
                          ) -> tuple[float, float]:
    """Eq. (9): v1 = u1/cos(theta), v2 = -3 sin(theta) sin^2(phi) u1/(l cos^2 theta) + l cos^3(theta) cos^2(phi) u2."""
    c = math.cos(theta)
    sp = math.sin(phi)
    cp = math.cos(phi)
    v1 = u1 / c
    v2 = -3.0 * math.sin(theta) * sp * sp * u1 / (wheelbase * c * c) + wheelbase * c * c * c * cp * cp * u2
    return v1, v2


def car_inputs_to_chained(v1: float, v2: float, theta: float, phi: float, wheelbase: float
                          ) -> tuple[float, float]:
    """Inverse of eq. (9): u1 = cos(theta) v1, u2 = (v2 + 3 sin(theta) sin^2(phi) u1/(l cos^2 theta))/(l cos^3 theta cos^2 phi)."""
    c = math.cos(theta)
    sp = math.sin(phi)
    cp = math.cos(phi)
    u1 = c * v1
    u2 = (v2 + 3.0 * math.sin(theta) * sp * sp * u1 / (wheelbase * c * c)) / (wheelbase * c * c * c * cp * cp)
    return u1, u2
