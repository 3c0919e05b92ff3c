"""Integration of a kinematic model over one control period with inputs held (zero-order hold)."""
from __future__ import annotations

import math

from car_common.types import State
from car_sim.models import StateDerivative, rear_drive


def rk4_step(f: StateDerivative, q: State, v1: float, v2: float, wheelbase: float, h: float) -> State:
    """One classical Runge-Kutta step of length ``h`` (s) with the inputs held constant."""
    x, y, th, ph = q
    k1 = f(x, y, th, ph, v1, v2, wheelbase)
    k2 = f(x + 0.5 * h * k1[0], y + 0.5 * h * k1[1], th + 0.5 * h * k1[2], ph + 0.5 * h * k1[3], v1, v2, wheelbase)
    k3 = f(x + 0.5 * h * k2[0], y + 0.5 * h * k2[1], th + 0.5 * h * k2[2], ph + 0.5 * h * k2[3], v1, v2, wheelbase)
    k4 = f(x + h * k3[0], y + h * k3[1], th + h * k3[2], ph + h * k3[3], v1, v2, wheelbase)
    s = h / 6.0
    return (x + s * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            y + s * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
            th + s * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]),
            ph + s * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]))


def rear_drive_arc(q: State, v1: float, wheelbase: float, h: float) -> State:
    """Exact solution of eq. (4) over ``h`` when the steering is still (v2 = 0): a straight
    segment or a circular arc of radius l / tan(phi)."""
    x, y, th, ph = q
    w = math.tan(ph) / wheelbase * v1  # yaw rate, rad/s
    dth = w * h
    if abs(dth) < 1e-9:
        # Second-order expansion of the arc: exact to rounding for |dth| this small.
        mid = th + 0.5 * dth
        return (x + v1 * h * math.cos(mid), y + v1 * h * math.sin(mid), th + dth, ph)
    r = v1 / w
    return (x + r * (math.sin(th + dth) - math.sin(th)),
            y - r * (math.cos(th + dth) - math.cos(th)), th + dth, ph)


def integrate(f: StateDerivative, q: State, v1: float, v2: float, wheelbase: float,
              duration: float, substeps: int) -> State:
    """Advance ``q`` by ``duration`` (s) with ``v1, v2`` held, using ``substeps`` RK4 steps.

    For the rear-drive model with v2 = 0 the exact arc is used instead (cheap and exact).
    """
    if f is rear_drive and v2 == 0.0:
        return rear_drive_arc(q, v1, wheelbase, duration)
    h = duration / substeps
    for _ in range(substeps):
        q = rk4_step(f, q, v1, v2, wheelbase, h)
    return q
