"""Chained forms (pure): the car-like robot, (2,4) case, eqs. (8)-(9), and the unicycle (3), (2,3) case (Sect. 2.3).

The car's chained form is defined only for |theta| < pi/2 (mod pi): ``cos(theta)`` appears in
denominators. Callers that may reach theta = +-pi/2 must guard with :func:`chained_singularity_margin`.
The unicycle's (2,3) transform is globally defined. General (2,n) machinery: :mod:`car_control.chained_general`.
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
    """Inverse of eq. (9): u1 = cos(theta) v1,
    u2 = (v2 + 3 sin(theta) sin^2(phi) u1/(l cos^2 theta))/(l cos^3 theta cos^2 phi)."""
    c = math.cos(theta)
    sp = math.sin(phi)
    cp = math.cos(phi)
    u1 = c * v1
    u2 = (v2 + 3.0 * math.sin(theta) * sp * sp * u1 / (wheelbase * c * c)) / (wheelbase * c * c * c * cp * cp)
    return u1, u2


# ---------------------------------------------------------------------------------------------
# Unicycle, (2,3) chained form (Sect. 2.3). Globally defined (no singularity).
# ---------------------------------------------------------------------------------------------
UnicycleChainedState = tuple[float, float, float]


def unicycle_to_chained(x: float, y: float, theta: float) -> UnicycleChainedState:
    """Sect. 2.3: x1 = -theta, x2 = x cos(theta) + y sin(theta), x3 = -x sin(theta) + y cos(theta)
    (x2, x3: the position in the frame attached to the robot body)."""
    c, s = math.cos(theta), math.sin(theta)
    return (-theta, x * c + y * s, -x * s + y * c)


def unicycle_from_chained(x1: float, x2: float, x3: float) -> tuple[float, float, float]:
    """Inverse of :func:`unicycle_to_chained`: theta = -x1, (x, y) = R(theta) (x2, x3)."""
    theta = -x1
    c, s = math.cos(theta), math.sin(theta)
    return (x2 * c - x3 * s, x2 * s + x3 * c, theta)


def unicycle_chained_inputs_to_unicycle(u1: float, u2: float, x3: float) -> tuple[float, float]:
    """Sect. 2.3: v1 = x3 u1 + u2 (linear velocity, m/s), v2 = -u1 (angular velocity, rad/s)."""
    return (x3 * u1 + u2, -u1)


def unicycle_inputs_to_chained(v1: float, v2: float, x3: float) -> tuple[float, float]:
    """Inverse of :func:`unicycle_chained_inputs_to_unicycle`: u1 = -v2, u2 = v1 + x3 v2."""
    return (-v2, v1 + x3 * v2)


def clamp_heading_for_chained(theta: float, margin: float) -> tuple[float, bool]:
    """``theta`` moved to the nearest angle with ``|cos(theta)| >= margin`` (same quadrant side), and
    whether it was moved: the guard for the chained-form singularity theta = +-pi/2 of (8)-(9)."""
    c = math.cos(theta)
    if abs(c) >= margin:
        return theta, False
    s = 1.0 if math.sin(theta) >= 0 else -1.0
    c_new = margin if c >= 0 else -margin
    return math.atan2(s * math.sqrt(1.0 - margin * margin), c_new), True


def clamp_steering(phi: float, margin: float) -> tuple[float, bool]:
    """``phi`` limited to ``|phi| <= pi/2 - margin`` (tan(phi) finite), and whether it was limited."""
    limit = 0.5 * math.pi - margin
    if abs(phi) <= limit:
        return phi, False
    return math.copysign(limit, phi), True


#: Smallest distance of |phi| from pi/2 used by the chained-form laws (tan(phi) finite), rad.
STEERING_MARGIN = 1e-6


def guarded_chained_state(state: tuple[float, float, float, float], wheelbase: float, heading_margin: float
                          ) -> tuple[ChainedState, float, float, list[str]]:
    """Eq. (8) of ``state`` with both singularity guards applied.

    Returns ``(x1..x4, theta_used, phi_used, guards)``: theta is moved to ``|cos theta| >=
    heading_margin`` (guard ``chained_singularity``) and phi to ``|phi| <= pi/2 - STEERING_MARGIN``
    (guard ``steering_singularity``); the inputs must go back through (9) with the same angles.
    """
    x, y, theta, phi = state
    guards = []
    theta_c, moved = clamp_heading_for_chained(theta, heading_margin)
    if moved:
        guards.append("chained_singularity")
    phi_c, limited = clamp_steering(phi, STEERING_MARGIN)
    if limited:
        guards.append("steering_singularity")
    return to_chained(x, y, theta_c, phi_c, wheelbase), theta_c, phi_c, guards
