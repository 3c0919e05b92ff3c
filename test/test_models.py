"""Vehicle models and their integration against closed-form solutions."""
import math

import pytest

from car_sim.integrate import integrate, rk4_step
from car_sim.models import front_drive, get_model, rear_drive, unicycle


def test_straight_line():
    q = integrate(rear_drive, (1.0, 2.0, 0.3, 0.0), 2.0, 0.0, 1.0, 1.5, 4)
    assert q == pytest.approx((1.0 + 3.0 * math.cos(0.3), 2.0 + 3.0 * math.sin(0.3), 0.3, 0.0), abs=1e-12)


@pytest.mark.parametrize("phi,wheelbase", [(0.4, 1.0), (-0.3, 0.1), (1.2, 2.0)])
def test_constant_steering_gives_circle_of_radius_l_over_tan_phi(phi, wheelbase):
    radius = wheelbase / math.tan(phi)
    centre = (0.0, radius)
    q = (0.0, 0.0, 0.0, phi)
    for _ in range(1000):
        # v2 = 0: exact arc; also check RK4 agrees with it
        q = integrate(rear_drive, q, 0.7, 0.0, wheelbase, 0.01, 4)
        assert math.hypot(q[0] - centre[0], q[1] - centre[1]) == pytest.approx(abs(radius), abs=1e-9)
    assert q[2] == pytest.approx(0.7 * 10.0 * math.tan(phi) / wheelbase, rel=1e-12)
    r = (0.0, 0.0, 0.0, phi)
    for _ in range(1000):
        r = rk4_step(rear_drive, r, 0.7, 0.0, wheelbase, 0.01)
    assert r == pytest.approx(q, abs=1e-8)


def test_steering_ramp_matches_closed_form_heading():
    # phi(t) = w t, theta(t) = -(v/(l w)) ln cos(w t) for the rear-drive model.
    v, w, wheelbase, t_end = 1.0, 0.2, 1.0, 3.0
    q = (0.0, 0.0, 0.0, 0.0)
    n = 300
    for _ in range(n):
        q = integrate(rear_drive, q, v, w, wheelbase, t_end / n, 4)
    assert q[3] == pytest.approx(w * t_end, abs=1e-12)
    assert q[2] == pytest.approx(-(v / (wheelbase * w)) * math.log(math.cos(w * t_end)), abs=1e-10)
    # position: integrate the closed-form heading with a fine Simpson rule
    m = 20000
    h = t_end / m

    def theta(t):
        return -(v / (wheelbase * w)) * math.log(math.cos(w * t))

    xs = sum((1 if i in (0, m) else 4 if i % 2 else 2) * v * math.cos(theta(i * h)) for i in range(m + 1)) * h / 3
    ys = sum((1 if i in (0, m) else 4 if i % 2 else 2) * v * math.sin(theta(i * h)) for i in range(m + 1)) * h / 3
    assert (q[0], q[1]) == pytest.approx((xs, ys), abs=1e-9)


def test_front_drive_turns_with_sin_phi():
    dx, dy, dth, dph = front_drive(0, 0, 0.0, 0.5, 2.0, 0.1, 1.5)
    assert (dx, dy, dth, dph) == pytest.approx((2.0 * math.cos(0.5), 0.0, 2.0 * math.sin(0.5) / 1.5, 0.1))


def test_unicycle_heading_rate():
    assert unicycle(0, 0, 0.2, 0.3, 1.0, 0.0, 2.0)[2] == pytest.approx(math.tan(0.3) / 2.0)


def test_unknown_model_refused():
    with pytest.raises(ValueError, match="rear_drive"):
        get_model("tank")
