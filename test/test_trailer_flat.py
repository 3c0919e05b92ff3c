"""Flatness reference of the car with trailers (car_control/reference/trailer_flat.py)."""
import math

import pytest

from car_common.trailer_geometry import last_axle
from car_control.curves import make_curve
from car_control.reference.derivatives import output_derivatives
from car_control.reference.flat_output import car_reference
from car_control.reference.trailer_flat import trailer_reference
from car_sim.trailers import trailer_dynamics


def test_curve_derivatives_of_any_order_extend_the_third_order_ones():
    for name, params in (("line", {"speed": 0.7, "heading": 0.4}),
                         ("circle", {"radius": 1.5, "angular_velocity": -0.6}),
                         ("eight", {"size": 1.2, "angular_frequency": 0.4}), ("sinusoid", {})):
        curve = make_curve(name, params)
        for t in (0.0, 0.7, 3.1):
            xs, ys = curve.derivatives_upto(t, 7)
            d = curve.derivatives(t)
            assert [xs[0], ys[0], xs[1], ys[1], xs[2], ys[2], xs[3], ys[3]] == pytest.approx(d, abs=1e-12)
            # higher orders: central differences of the order below
            h = 1e-5
            up, down = curve.derivatives_upto(t + h, 7), curve.derivatives_upto(t - h, 7)
            for k in range(4, 8):
                assert xs[k] == pytest.approx((up[0][k - 1] - down[0][k - 1]) / (2 * h), rel=1e-6, abs=1e-8)
                assert ys[k] == pytest.approx((up[1][k - 1] - down[1][k - 1]) / (2 * h), rel=1e-6, abs=1e-8)
    with pytest.raises(ValueError, match="no derivatives beyond third order"):
        make_curve("cusp").derivatives_upto(0.0, 5)
    with pytest.raises(ValueError, match="trailer laws need"):
        output_derivatives(object(), 0.0, 5)


def test_no_trailer_is_car_reference():
    curve = make_curve("eight", {"size": 1.0, "angular_frequency": 0.5})
    for direction in (1, -1):
        for t in (0.0, 1.3, 4.0, 7.7):
            xs, ys = curve.derivatives_upto(t, 3)
            ref = trailer_reference(xs, ys, direction, 0.3, ())
            sample = curve.sample(t)
            sample = type(sample)(*[getattr(sample, f) for f in ("x", "y", "dx", "dy", "ddx", "ddy", "dddx", "dddy")],
                                  direction=direction)
            car = car_reference(sample, 0.3)
            assert ref.state == pytest.approx((car.x, car.y, car.theta, car.phi), abs=1e-12)
            assert (ref.v1, ref.v2) == pytest.approx((car.v1, car.v2), abs=1e-12)


def rk4_nonautonomous(q, inputs, ell, lengths, t0, dt, steps):
    t = t0
    for _ in range(steps):
        def f(tt, qq):
            return trailer_dynamics(qq, *inputs(tt), ell, lengths)
        k1 = f(t, q)
        k2 = f(t + dt / 2, [a + dt / 2 * b for a, b in zip(q, k1)])
        k3 = f(t + dt / 2, [a + dt / 2 * b for a, b in zip(q, k2)])
        k4 = f(t + dt, [a + dt * b for a, b in zip(q, k3)])
        q = [a + dt / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(q, k1, k2, k3, k4)]
        t += dt
    return q


@pytest.mark.parametrize("lengths,curve_name,params", [
    ((0.15,), "eight", {"size": 1.0, "angular_frequency": 0.5}),
    ((0.15, 0.15), "circle", {"radius": 1.0, "angular_velocity": 0.5}),
    ((0.2, 0.1, 0.15), "eight", {"size": 1.5, "angular_frequency": 0.3}),
])
def test_reference_inputs_reproduce_the_reference_states(lengths, curve_name, params):
    ell = 0.1
    curve = make_curve(curve_name, params)
    order = len(lengths) + 3

    def ref(t):
        xs, ys = curve.derivatives_upto(t, order)
        return trailer_reference(xs, ys, 1, ell, lengths)

    q0 = list(ref(0.0).state)
    xn, yn, _ = last_axle(q0, lengths)
    assert (xn, yn) == pytest.approx(curve.derivatives_upto(0.0, 0)[0] + curve.derivatives_upto(0.0, 0)[1], abs=1e-12)
    q = rk4_nonautonomous(q0, lambda t: (ref(t).v1, ref(t).v2), ell, lengths, 0.0, 0.01, 1000)
    expected = ref(10.0).state
    diff = [a - b for a, b in zip(q, expected)]
    diff[2:] = [math.atan2(math.sin(d), math.cos(d)) for d in diff[2:]]
    assert max(abs(d) for d in diff) < 1e-7, diff   # RK4 at 0.01 s over 10 s
