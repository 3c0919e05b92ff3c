"""Chained forms: car (8)-(9) and unicycle (2,3) transform of Sect. 2.3."""
import math

import pytest

from car_control.chained import (
    car_inputs_to_chained,
    chained_inputs_to_car,
    clamp_heading_for_chained,
    clamp_steering,
    from_chained,
    to_chained,
    unicycle_chained_inputs_to_unicycle,
    unicycle_from_chained,
    unicycle_inputs_to_chained,
    unicycle_to_chained,
)
from car_sim.models import rear_drive, unicycle


def _numeric_rate(transform, q, qdot, h=1e-6):
    plus = transform(*[a + h * b for a, b in zip(q, qdot)])
    minus = transform(*[a - h * b for a, b in zip(q, qdot)])
    return [(p - m) / (2 * h) for p, m in zip(plus, minus)]


@pytest.mark.parametrize("q", [(0.3, -0.2, 0.4, 0.2), (1.0, 2.0, -1.1, -0.5), (0.0, 0.0, 2.8, 0.3)])
def test_car_chained_roundtrip_and_dynamics(q):
    wheelbase = 0.7
    x = to_chained(*q, wheelbase)
    back = from_chained(*x, wheelbase)
    theta = math.atan(math.tan(q[2]))  # (8) is defined modulo pi in theta
    assert back[0] == pytest.approx(q[0]) and back[1] == pytest.approx(q[1])
    assert back[2] == pytest.approx(theta)
    u1, u2 = 0.8, -1.3
    v1, v2 = chained_inputs_to_car(u1, u2, q[2], q[3], wheelbase)
    assert car_inputs_to_chained(v1, v2, q[2], q[3], wheelbase) == pytest.approx((u1, u2))
    rate = _numeric_rate(lambda a, b, c, d: to_chained(a, b, c, d, wheelbase), q, rear_drive(*q, v1, v2, wheelbase))
    assert rate == pytest.approx([u1, u2, x[1] * u1, x[2] * u1], rel=1e-6, abs=1e-6)  # (10)


@pytest.mark.parametrize("q", [(0.3, -0.2, 0.4), (-1.0, 2.0, 3.0), (5.0, -4.0, -2.0)])
def test_unicycle_chained_roundtrip_and_dynamics(q):
    x = unicycle_to_chained(*q)
    assert unicycle_from_chained(*x) == pytest.approx(q)
    u1, u2 = 0.6, -0.9
    v1, v2 = unicycle_chained_inputs_to_unicycle(u1, u2, x[2])
    assert unicycle_inputs_to_chained(v1, v2, x[2]) == pytest.approx((u1, u2))
    # Unicycle (3): x' = cos v1, y' = sin v1, theta' = v2.
    qdot = (math.cos(q[2]) * v1, math.sin(q[2]) * v1, v2)
    rate = _numeric_rate(unicycle_to_chained, q, qdot)
    assert rate == pytest.approx([u1, u2, x[1] * u1], rel=1e-6, abs=1e-6)  # (2,3) chained form


def test_unicycle_body_frame_meaning():
    # x2, x3 are the position in the frame attached to the body.
    x1, x2, x3 = unicycle_to_chained(1.0, 0.0, math.pi / 2)
    assert (x1, x2, x3) == pytest.approx((-math.pi / 2, 0.0, -1.0), abs=1e-12)
    assert unicycle is not None


def test_clamps():
    th, moved = clamp_heading_for_chained(math.pi / 2, 0.05)
    assert moved and abs(math.cos(th)) == pytest.approx(0.05) and math.sin(th) > 0
    th, moved = clamp_heading_for_chained(-math.pi / 2 - 0.01, 0.05)
    assert moved and abs(math.cos(th)) == pytest.approx(0.05) and math.cos(th) < 0 and math.sin(th) < 0
    assert clamp_heading_for_chained(0.3, 0.05) == (0.3, False)
    phi, limited = clamp_steering(2.0, 1e-3)
    assert limited and phi == pytest.approx(math.pi / 2 - 1e-3)
    assert clamp_steering(-0.2, 1e-3) == (-0.2, False)
