"""Truncated power series (car_control/series.py) against closed-form Taylor coefficients."""
import math

import pytest

from car_control.series import Series, atan2, sin_cos, sqrt

M = 8


def taylor(f_derivs):
    return [d / math.factorial(k) for k, d in enumerate(f_derivs)]


def test_product_and_quotient_of_known_series():
    e = Series([1 / math.factorial(k) for k in range(M)])            # exp(t)
    geometric = Series([1.0] * M)                                      # 1/(1-t)
    one_minus_t = Series.linear(1.0, -1.0, M)
    assert (one_minus_t * geometric).c == pytest.approx([1.0] + [0.0] * (M - 1), abs=1e-15)
    assert (1.0 / one_minus_t).c == pytest.approx(geometric.c)
    assert (e * e).c == pytest.approx([2 ** k / math.factorial(k) for k in range(M)])
    assert ((e * e) / e).c == pytest.approx(e.c)
    assert (e - e).c == pytest.approx([0.0] * M)
    assert (2.0 - e + 3.0).c[0] == pytest.approx(4.0)
    with pytest.raises(ZeroDivisionError):
        e / Series([0.0, 1.0])


def test_sin_cos_of_linear_and_of_a_series():
    a = Series.linear(0.3, 2.0, M)
    s, c = sin_cos(a)
    assert s.c == pytest.approx(taylor([2 ** k * math.sin(0.3 + k * math.pi / 2) for k in range(M)]))
    assert c.c == pytest.approx(taylor([2 ** k * math.cos(0.3 + k * math.pi / 2) for k in range(M)]))
    b = Series([0.2, -0.5, 0.7, 0.1, 0.0, 0.3, -0.2, 0.05])
    s, c = sin_cos(b)
    assert (s * s + c * c).c == pytest.approx([1.0] + [0.0] * (M - 1), abs=1e-14)
    for t in (0.01, -0.02):   # the truncated polynomial agrees with sin(b(t)) to O(t^M)
        assert s(t) == pytest.approx(math.sin(b(t)), abs=1e-13)


def test_sqrt_atan2_derivative_integral():
    a = Series([4.0, 1.0, -0.5, 0.3, 0.0, 0.0, 0.1, 0.0])
    r = sqrt(a)
    assert (r * r).c == pytest.approx(a.c)
    with pytest.raises(ValueError):
        sqrt(Series([-1.0, 0.0]))
    x, y = Series.linear(1.0, 0.2, M), Series([0.5, 1.0, -0.3, 0.0, 0.2, 0.0, 0.0, 0.0])
    ang = atan2(y, x)
    for t in (0.01, -0.015):
        assert ang(t) == pytest.approx(math.atan2(y(t), x(t)), abs=1e-12)
    assert atan2(Series([0.0, 1.0]), Series([-1.0, 0.0]), near=-3.0)[0] == pytest.approx(-math.pi)
    e = Series([1 / math.factorial(k) for k in range(M)])
    assert e.derivative().c == pytest.approx(e.c[:-1])
    assert e.truncated(M - 1).integral(1.0).c == pytest.approx(e.c)
    assert Series.from_derivatives([1.0, 2.0, 6.0]).c == pytest.approx([1.0, 2.0, 3.0])
    assert Series([1.0, 2.0, 3.0]).derivatives() == pytest.approx([1.0, 2.0, 6.0])
