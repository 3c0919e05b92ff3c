"""The N-trailer chained form (car_control/trailer_chained.py) and the hitch guard (strategies/_hitch.py)."""
import math
import random

import pytest

from car_common.trailer_geometry import last_axle
from car_control.chained import car_inputs_to_chained, chained_inputs_to_car, to_chained
from car_control.series import Series
from car_control.strategies._hitch import RECOVERY_SPEED, RECOVERY_STEERING_GAIN, HitchGuard, hitch_guard
from car_control.trailer_chained import (
    ChainedDomainError,
    CirclePathFrame,
    GoalFrame,
    chained_inputs,
    chained_point,
    chained_problem,
    vehicle_inputs,
)
from car_sim.trailers import trailer_dynamics, trailer_rk4


def random_state(rng, n_trailers, heading=0.0):
    """A state well inside the domain: last-trailer heading near ``heading``, hitches in (-0.6, 0.6)."""
    hitches = [rng.uniform(-0.6, 0.6) for _ in range(n_trailers)]
    theta_n = heading + rng.uniform(-0.7, 0.7)
    theta = theta_n + sum(hitches)
    headings, previous = [], theta
    for b in hitches:
        previous -= b
        headings.append(previous)
    return (rng.uniform(-1, 1), rng.uniform(-1, 1), theta, rng.uniform(-0.6, 0.6), *headings)


def test_no_trailer_is_the_chapters_8_and_9():
    rng = random.Random(3)
    for _ in range(20):
        state = (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-1.2, 1.2), rng.uniform(-1.0, 1.0))
        ell = rng.uniform(0.5, 2.0)
        p = chained_point(state, ell, (), GoalFrame())
        assert p.z == pytest.approx(to_chained(*state, ell), rel=1e-12, abs=1e-12)
        v1, v2 = rng.uniform(-1, 1), rng.uniform(-1, 1)
        assert chained_inputs(p, v1, v2) == pytest.approx(car_inputs_to_chained(v1, v2, state[2], state[3], ell))
        u1, u2 = rng.uniform(-1, 1), rng.uniform(-1, 1)
        assert vehicle_inputs(p, u1, u2) == pytest.approx(chained_inputs_to_car(u1, u2, state[2], state[3], ell))


def test_one_trailer_is_the_seed_notes_closed_form():
    rng = random.Random(4)
    for _ in range(20):
        ell, d = rng.uniform(0.5, 2.0), rng.uniform(0.5, 2.0)
        x, y, theta, phi, theta1 = random_state(rng, 1)
        b = theta - theta1
        c1, cb = math.cos(theta1), math.cos(b)
        z2 = (math.tan(phi) / (ell * d * cb ** 3 * c1 ** 4) - math.sin(b) / (d * d * cb ** 3 * c1 ** 4)
              + 3 * math.tan(b) ** 2 * math.tan(theta1) / (d * d * c1 ** 4))
        z3 = math.tan(b) / (d * c1 ** 3)
        xn, yn = x - d * math.cos(theta1), y - d * math.sin(theta1)
        p = chained_point((x, y, theta, phi, theta1), ell, (d,), GoalFrame())
        assert p.z == pytest.approx((xn, z2, z3, math.tan(theta1), yn), rel=1e-10, abs=1e-12)
        assert p.drive_gain == pytest.approx(cb * c1, rel=1e-12)
        assert p.z2_steer == pytest.approx(1.0 / (ell * d * math.cos(phi) ** 2 * cb ** 3 * c1 ** 4), rel=1e-10)


@pytest.mark.parametrize("n_trailers", [1, 2, 3])
@pytest.mark.parametrize("frame_kind", ["goal", "circle"])
def test_chained_form_against_finite_differences_of_the_model(n_trailers, frame_kind):
    """z_1' = u_1, z_2' = u_2, z_k' = z_{k-1} u_1 (k = 3..n) along the model's vector field."""
    rng = random.Random(10 * n_trailers + (frame_kind == "circle"))
    for _ in range(8):
        ell = rng.uniform(0.7, 1.5)
        lengths = tuple(rng.uniform(0.7, 1.5) for _ in range(n_trailers))
        if frame_kind == "goal":
            frame = GoalFrame(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3))
            state = random_state(rng, n_trailers, frame.heading)
        else:   # the last axle at angle a, distance r from the centre, heading near the travel direction
            frame = CirclePathFrame(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(4, 8),
                                    rng.choice((1, -1)), angle_near=rng.uniform(-3, 3))
            a = frame.angle_near + rng.uniform(-0.5, 0.5)
            r = frame.radius + rng.uniform(-0.5, 0.5)
            state = random_state(rng, n_trailers, a + frame.direction * math.pi / 2)
            xn, yn, _ = last_axle(state, lengths)
            state = (state[0] + frame.cx + r * math.cos(a) - xn, state[1] + frame.cy + r * math.sin(a) - yn,
                     *state[2:])
        assert chained_problem(state, ell, lengths, frame, 0.05) == ""
        v1, v2 = rng.uniform(-1, 1), rng.uniform(-1, 1)
        p = chained_point(state, ell, lengths, frame)
        f = trailer_dynamics(state, v1, v2, ell, lengths)
        h = 1e-5
        zp = chained_point([a + h * b for a, b in zip(state, f)], ell, lengths, frame).z
        zm = chained_point([a - h * b for a, b in zip(state, f)], ell, lengths, frame).z
        dz = [(a - b) / (2 * h) for a, b in zip(zp, zm)]
        u1, u2 = chained_inputs(p, v1, v2)
        predicted = [u1, u2] + [p.z[k - 2] * u1 for k in range(3, len(p.z) + 1)]
        scale = max(1.0, max(abs(v) for v in predicted))
        assert dz == pytest.approx(predicted, abs=1e-6 * scale)
        assert len(p.z) == n_trailers + 4
        # and the inverse map
        assert vehicle_inputs(p, u1, u2) == pytest.approx((v1, v2), rel=1e-9, abs=1e-12)
        # a finite step of the RK4 agrees too (to first order in the step)
        q = trailer_rk4(state, v1, v2, ell, lengths, 1e-4)
        step = chained_point(q, ell, lengths, frame).z
        assert [(a - b) / 1e-4 for a, b in zip(step, p.z)] == pytest.approx(predicted, abs=1e-2 * scale)


def test_frames_are_what_they_say():
    g = GoalFrame(1.0, 2.0, math.pi / 2)
    assert g.point(1.0, 3.0) == pytest.approx((1.0, 0.0))     # one metre along the heading
    assert g.point(0.0, 2.0) == pytest.approx((0.0, 1.0))     # one metre to its left
    ccw = CirclePathFrame(0.0, 0.0, 2.0, 1)
    assert ccw.point(1.5, 0.0) == pytest.approx((0.0, 0.5))   # inside = left of counter-clockwise travel
    assert ccw.point(0.0, 2.0) == pytest.approx((math.pi, 0.0))
    assert ccw.heading_at(2.0, 0.0) == pytest.approx(math.pi / 2)
    cw = CirclePathFrame(0.0, 0.0, 2.0, -1)
    assert cw.point(2.5, 0.0) == pytest.approx((0.0, 0.5))    # outside = left of clockwise travel
    assert cw.point(0.0, -2.0) == pytest.approx((math.pi, 0.0))
    assert cw.heading_at(2.0, 0.0) == pytest.approx(-math.pi / 2)
    for frame in (g, ccw, cw):   # the series map's constant terms are the point map
        z1, zn = frame.coordinates(Series([0.7, 0.1]), Series([-1.3, 0.2]))
        assert (z1[0], zn[0]) == pytest.approx(frame.point(0.7, -1.3), abs=1e-14)
    near = CirclePathFrame(0.0, 0.0, 1.0, 1, angle_near=2 * math.pi)
    assert near.point(1.0, 0.0)[0] == pytest.approx(2 * math.pi)
    with pytest.raises(ValueError, match="radius"):
        CirclePathFrame(0.0, 0.0, 0.0)


def test_chained_problem_names_the_violated_condition():
    lengths = (1.0, 1.0)
    frame = GoalFrame()
    ok = (0.0, 0.0, 0.2, 0.1, 0.1, 0.0)
    assert chained_problem(ok, 1.0, lengths, frame, 0.05) == ""
    assert chained_problem((0.0, 0.0, 1.6, 0.1, 1.6, 1.6), 1.0, lengths, frame, 0.05) == "last_heading"
    assert chained_problem((0.0, 0.0, 1.53, 0.1, 0.0, 0.0), 1.0, lengths, frame, 0.05) == "hitch_1"
    assert chained_problem((0.0, 0.0, 0.2, 0.1, -0.3, -1.53), 1.0, lengths, frame, 0.05) == "last_heading"
    assert chained_problem((0.0, 0.0, 0.2, 0.1, 1.0, -0.53), 1.0, lengths, frame, 0.05) == "hitch_2"
    assert chained_problem((0.0, 0.0, 0.2, 1.55, 0.1, 0.0), 1.0, lengths, frame, 0.05) == "steering"
    assert chained_problem((0.0, 0.0, 0.2, 1.5, 0.1, 0.0), 1.0, lengths, frame, 0.0) == ""
    # heading measured from the frame heading
    assert chained_problem(ok, 1.0, lengths, GoalFrame(heading=math.pi), 0.05) == "last_heading"
    circle = CirclePathFrame(2.0, 0.0, 1.0)     # the last axle of this state is at (2, 0), the centre
    assert chained_problem((4.0, 0.0, 0.0, 0.0, 0.0, 0.0), 1.0, lengths, circle, 0.05) == "path_centre"
    with pytest.raises(ChainedDomainError, match="hitch_1"):
        chained_point((0.0, 0.0, 1.6, 0.1, 0.0, 0.0), 1.0, lengths, frame)
    with pytest.raises(ChainedDomainError, match="last_heading"):
        chained_point((0.0, 0.0, 1.6, 0.1, 1.6, 1.6), 1.0, lengths, frame)


def test_hitch_guard_stops_only_a_growing_hitch_angle():
    ell, lengths = 1.0, (1.0, 1.0)
    # beta_1 = 1.3 >= 1.2: driving forward with the car turning hard left grows it
    state = (0.0, 0.0, 1.3, 1.2, 0.0, 0.0)
    assert hitch_guard(state, ell, lengths, 1.2, 1.0, 0.0) == (0.0, 0.0, "hitch_limit")
    # the rate must come from the model: check its sign against it
    f = trailer_dynamics(state, 1.0, 0.0, ell, lengths)
    assert f[2] - f[4] > 0
    # reversing (v1 < 0) shrinks it here: passes
    assert hitch_guard(state, ell, lengths, 1.2, -1.0, 0.3) == (-1.0, 0.3, "")
    # forward with the car steering gently, the trailer catches up: theta' - theta_1' < 0, passes
    right = (0.0, 0.0, 1.3, 0.5, 0.0, 0.0)
    f = trailer_dynamics(right, 1.0, 0.0, ell, lengths)
    assert f[2] - f[4] < 0
    assert hitch_guard(right, ell, lengths, 1.2, 1.0, 0.0) == (1.0, 0.0, "")
    # below the limit: passes whatever the command
    assert hitch_guard(state, ell, lengths, 1.4, 1.0, 0.0) == (1.0, 0.0, "")
    # the second hitch: beta_2 = -1.25, reversing grows |beta_2|
    second = (0.0, 0.0, 0.0, 0.0, 0.0, 1.25)
    f = trailer_dynamics(second, -1.0, 0.0, ell, lengths)
    assert (0.0 - 1.25) * (f[4] - f[5]) > 0
    assert hitch_guard(second, ell, lengths, 1.2, -1.0, 0.0) == (0.0, 0.0, "hitch_limit")
    assert hitch_guard(second, ell, lengths, 1.2, 1.0, 0.0) == (1.0, 0.0, "")
    for bad in (0.0, math.pi / 2, -1.0, math.nan):
        with pytest.raises(ValueError, match="hitch_limit"):
            hitch_guard(state, ell, lengths, bad, 1.0, 0.0)


def test_hitch_guard_recovers_forward_and_releases_below_the_limit():
    """HitchGuard: at the limit a growing command becomes the recovery (forward, steering straightened)
    and stays so until every |beta_i| is RELEASE_MARGIN below the limit; then the law's command passes;
    the recovery straightens the trailer in the model (car_sim.trailers) and so ends."""
    from car_sim.trailers import trailer_rk4

    ell, lengths = 1.0, (1.0,)
    guard = HitchGuard(1.2)
    state = (0.0, 0.0, 1.3, 1.2, 0.0)                        # beta_1 = 1.3, the car turning hard left
    assert guard.apply(state, ell, lengths, -1.0, 0.0) == (-1.0, 0.0, "")   # reversing shrinks it here
    law = (1.0, 0.0)                                         # forward grows it
    out = guard.apply(state, ell, lengths, *law)
    assert out == (RECOVERY_SPEED, -RECOVERY_STEERING_GAIN * 1.2, "hitch_limit") and guard.active
    # below the limit but within the release margin: still recovering, whatever the law asks
    assert guard.apply((0.0, 0.0, 1.15, 0.2, 0.0), ell, lengths, -1.0, 0.0)[2] == "hitch_limit"
    # the recovery itself brings beta_1 down and ends
    steps = 0
    while guard.active:
        v1, v2, _ = guard.apply(state, ell, lengths, *law)
        state = trailer_rk4(state, v1, v2, ell, lengths, 0.01)
        steps += 1
        assert steps < 5000
    assert abs(state[2] - state[4]) <= 1.1 + 1e-12
    assert guard.apply(state, ell, lengths, 0.3, 0.1) == (0.3, 0.1, "")
    assert guard.recoveries == 1
    with pytest.raises(ValueError, match="hitch_limit"):
        HitchGuard(math.pi / 2)
