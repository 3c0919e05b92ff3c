"""Pure actuator non-idealities of the steering and drive (no ROS): backlash, dead zone, understeer.

Each function is one closed-form map, used by :class:`car_sim.vehicle.Vehicle` and tested on its own.
"""
from __future__ import annotations

#: Standard gravity, m/s^2 (lateral acceleration in the understeer gradient is measured in g).
GRAVITY = 9.80665


def backlash_follow(wheel: float, actuator: float, width: float) -> float:
    """The wheel angle (rad) after the actuator moved to ``actuator`` (rad) through a play band of
    ``width`` b (rad): the classic backlash (hysteresis) operator. The wheel stays where it is while
    the actuator is within b/2 of it and is dragged along at b/2 otherwise, so a reversal of the
    actuator loses b before the wheel moves (Tao & Kokotovic, "Adaptive control of systems with
    backlash", Automatica 29(2), 1993, eq. 1)."""
    half = 0.5 * width
    if actuator - wheel > half:
        return actuator - half
    if actuator - wheel < -half:
        return actuator + half
    return wheel


def dead_zone(value: float, threshold: float) -> float:
    """``value`` when |value| >= ``threshold``, else 0: a command too small to overcome static
    friction does nothing (the actuator's dead zone; Tao & Kokotovic 1994, "Adaptive control of
    plants with unknown dead-zones", IEEE TAC 39(1), with unit slope)."""
    return 0.0 if abs(value) < threshold else value


def understeer_wheelbase(wheelbase: float, drive_velocity: float, gradient: float) -> float:
    """The wheelbase (m) that makes the kinematic model understeer with gradient K_us (rad per g).

    The linear bicycle model's steady-state turn (Gillespie, "Fundamentals of Vehicle Dynamics",
    SAE 1992, eq. 6-15; Rajamani, "Vehicle Dynamics and Control", 2nd ed. 2012, eq. 3.19) is
    delta = l / R + K_us a_y / g with a_y = v1^2 / R. With tan(phi) for delta the curvature is

        1/R = tan(phi) / (l + K_us v1^2 / g) = tan(phi) / l / (1 + K_us v1^2 / (g l)),

    i.e. the chapter's model (eq. 4) with l replaced by l + K_us v1^2 / g: the steering loses effect
    with the square of the speed, and K_us = 0 is the kinematic model exactly.
    """
    if gradient == 0.0:
        return wheelbase
    return wheelbase + gradient * drive_velocity * drive_velocity / GRAVITY
