"""The N-trailer model (car_sim/trailers.py) and its geometry (car_common/trailer_geometry.py) against
closed forms and finite differences (seed notes, "Car with N on-axle trailers")."""
import math

import pytest

from car_common.trailer_geometry import axle_positions, hitch_angles, last_axle, trailer_headings_from_hitches
from car_sim.trailers import trailer_dynamics, trailer_rk4


def test_one_trailer_on_a_circle_settles_at_sin_beta_equal_d_over_r():
    """A car driving a circle of rear-axle radius R = l / tan(phi) pulls its trailer onto the
    steady hitch angle sin(beta) = d / R (the trailer's axle then runs a circle of radius sqrt(R^2 - d^2))."""
    wheelbase, d, phi = 1.0, 0.8, 0.3
    radius = wheelbase / math.tan(phi)
    q = (0.0, 0.0, 0.0, phi, 0.0)
    for _ in range(400):                      # 40 s at 1 m/s: many time constants d / v1
        q = trailer_rk4(q, 1.0, 0.0, wheelbase, (d,), 0.1, 4)
    beta = q[2] - q[4]
    assert math.sin(beta) == pytest.approx(d / radius, abs=1e-9)
    px, py = axle_positions(q[0], q[1], q[4:], (d,))[1]
    cx, cy = 0.0, radius                      # centre of the car's circle (start at the origin, heading 0, left turn)
    assert math.hypot(px - cx, py - cy) == pytest.approx(math.sqrt(radius ** 2 - d ** 2), abs=1e-9)


def test_two_trailers_on_a_circle_settle_one_after_the_other():
    """Trailer 2 sees axle 1 on a circle of radius R_1 = sqrt(R^2 - d_1^2): sin(beta_2) = d_2 / R_1."""
    wheelbase, d1, d2, phi = 1.0, 1.0, 0.6, 0.25
    radius = wheelbase / math.tan(phi)
    q = (0.0, 0.0, 0.0, phi, 0.0, 0.0)
    for _ in range(800):
        q = trailer_rk4(q, 1.0, 0.0, wheelbase, (d1, d2), 0.1, 4)
    beta1, beta2 = hitch_angles(q[2], q[4:])
    assert math.sin(beta1) == pytest.approx(d1 / radius, abs=1e-9)
    assert math.sin(beta2) == pytest.approx(d2 / math.sqrt(radius ** 2 - d1 ** 2), abs=1e-9)


@pytest.mark.parametrize("v1", [1.0, -0.5])
def test_straight_line_hitch_angle_decays_as_tan_half_beta(v1):
    """Driving straight (phi = 0): beta' = -(v1 / d) sin(beta), so
    tan(beta/2) = tan(beta0/2) exp(-v1 t / d) (it grows when reversing: the jackknife instability)."""
    d, beta0 = 1.5, 0.6
    q = (0.0, 0.0, 0.0, 0.0, -beta0)          # theta_1 = theta - beta0
    t = 0.0
    for _ in range(50):
        q = trailer_rk4(q, v1, 0.0, 1.0, (d,), 0.1, 8)
        t += 0.1
        beta = q[2] - q[4]
        assert math.tan(beta / 2) == pytest.approx(math.tan(beta0 / 2) * math.exp(-v1 * t / d), rel=1e-9)
    assert q[2] == 0.0 and q[1] == 0.0       # the car itself drives straight along x


def _error(substeps: int) -> float:
    q0 = (0.3, -0.2, 0.4, 0.2, 0.1, -0.3, 0.2)
    lengths = (0.9, 1.2, 0.7)
    exact = trailer_rk4(q0, 1.3, -0.4, 1.1, lengths, 2.0, 4096)
    q = trailer_rk4(q0, 1.3, -0.4, 1.1, lengths, 2.0, substeps)
    return max(abs(a - b) for a, b in zip(q, exact))


def test_rk4_converges_with_order_four():
    errors = [_error(n) for n in (8, 16, 32)]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(3.7 < p < 4.3 for p in orders), orders
    assert errors[-1] < 2e-7   # 32 steps of 62.5 ms


def test_each_axle_moves_at_v1_prod_cos_beta_along_its_heading():
    """dp_i/dt = v1 prod_{j<=i} cos(beta_j) (cos theta_i, sin theta_i): the zero-slip constraint of
    every axle, checked by central differences of axle_positions along the model's flow."""
    lengths = (1.0, 0.7, 1.3)
    q = (0.5, 1.0, 0.3, 0.25, 0.1, -0.2, 0.15)
    v1, v2, wheelbase, h = 1.2, 0.3, 1.0, 1e-4
    ahead = trailer_rk4(q, v1, v2, wheelbase, lengths, h, 2)
    behind = trailer_rk4(q, v1, v2, wheelbase, lengths, -h, 2)
    pa = axle_positions(ahead[0], ahead[1], ahead[4:], lengths)
    pb = axle_positions(behind[0], behind[1], behind[4:], lengths)
    betas = hitch_angles(q[2], q[4:])
    headings = (q[2], *q[4:])
    speed = v1
    for i in range(len(lengths) + 1):
        if i:
            speed *= math.cos(betas[i - 1])
        vx, vy = ((a - b) / (2 * h) for a, b in zip(pa[i], pb[i]))
        assert vx == pytest.approx(speed * math.cos(headings[i]), abs=1e-7)
        assert vy == pytest.approx(speed * math.sin(headings[i]), abs=1e-7)


def test_dynamics_of_the_car_part_is_eq_4():
    q = (1.0, 2.0, 0.4, 0.3, 0.2)
    f = trailer_dynamics(q, 1.5, -0.2, 0.9, (1.0,))
    assert f[:4] == [1.5 * math.cos(0.4), 1.5 * math.sin(0.4), 1.5 * math.tan(0.3) / 0.9, -0.2]
    assert f[4] == pytest.approx(1.5 * math.sin(0.4 - 0.2) / 1.0)


def test_geometry_round_trips_and_last_axle():
    headings = (0.3, -0.1, 0.5)
    betas = hitch_angles(0.2, headings)
    assert betas == pytest.approx((0.2 - 0.3, 0.3 + 0.1, -0.1 - 0.5))
    assert trailer_headings_from_hitches(0.2, betas) == pytest.approx(headings)
    lengths = (1.0, 2.0, 0.5)
    x, y, theta = last_axle((1.0, 1.0, 0.2, 0.0, *headings), lengths)
    ex = 1.0 - sum(d * math.cos(h) for d, h in zip(lengths, headings))
    ey = 1.0 - sum(d * math.sin(h) for d, h in zip(lengths, headings))
    assert (x, y, theta) == pytest.approx((ex, ey, 0.5))
    assert last_axle((1.0, 2.0, 0.3, 0.1), ()) == (1.0, 2.0, 0.3)


def test_state_length_must_match_the_trailers():
    with pytest.raises(ValueError, match="state of length 5 for 2 trailers"):
        trailer_rk4((0.0, 0.0, 0.0, 0.0, 0.0), 1.0, 0.0, 1.0, (1.0, 1.0), 0.1)
    with pytest.raises(ValueError, match="2 trailer headings for 1 trailers"):
        axle_positions(0.0, 0.0, (0.0, 0.0), (1.0,))
