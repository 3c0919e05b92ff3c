"""The baselines' steering servo (car_control.strategies._steering)."""
import math

import pytest

from car_control.strategies import BUILTIN_STRATEGIES
from car_control.strategies._steering import clip, curvature_to_steering, steering_rate_to


def test_the_servo_is_first_order_towards_the_clipped_angle():
    assert steering_rate_to(0.3, 0.1, 20.0, 1.0) == pytest.approx(20.0 * 0.2)
    assert steering_rate_to(2.0, 0.0, 10.0, 0.6) == pytest.approx(6.0)      # clipped at 0.6 rad
    assert steering_rate_to(-2.0, 0.0, 10.0, 0.6) == pytest.approx(-6.0)
    # phi' = k (delta - phi) from 0: phi(t) = delta (1 - exp(-k t)); explicit Euler at 1 ms
    phi, h = 0.0, 1e-3
    for _ in range(100):
        phi += h * steering_rate_to(0.4, phi, 20.0, 1.0)
    assert phi == pytest.approx(0.4 * (1 - math.exp(-20.0 * 0.1)), rel=2e-2)


def test_curvature_of_a_circle_gives_the_steady_steering_angle():
    assert curvature_to_steering(1 / 3, 1.0) == pytest.approx(math.atan(1 / 3))
    assert clip(5.0, 1.0) == 1.0 and clip(-5.0, 1.0) == -1.0


def test_the_helper_module_is_not_a_strategy():
    assert "_steering" not in BUILTIN_STRATEGIES
