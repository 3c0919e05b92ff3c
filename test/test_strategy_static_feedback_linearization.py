"""Static input-output linearisation (35)-(37)."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from car_control.curves import make_curve
from car_control.strategies import make_strategy
from car_control.strategies.static_feedback_linearization import decoupling_matrix, output_point
from car_sim.models import rear_drive
from closed_loop_helpers import closed_loop


@pytest.mark.parametrize("q", [(0.1, 0.2, 0.3, 0.4), (1.0, -1.0, 2.5, -0.7)])
def test_decoupling_matrix_is_the_output_jacobian(q):
    wheelbase, d, v1, v2, h = 0.8, 0.3, 0.7, -0.4, 1e-6
    qdot = rear_drive(*q, v1, v2, wheelbase)
    p = output_point(*[a + h * b for a, b in zip(q, qdot)], wheelbase, d)
    m = output_point(*[a - h * b for a, b in zip(q, qdot)], wheelbase, d)
    a11, a12, a21, a22 = decoupling_matrix(q[2], q[3], wheelbase, d)
    assert [(p[0] - m[0]) / (2 * h), (p[1] - m[1]) / (2 * h)] == pytest.approx(
        [a11 * v1 + a12 * v2, a21 * v1 + a22 * v2], rel=1e-6)
    assert a11 * a22 - a12 * a21 == pytest.approx(d / math.cos(q[3]))  # det A = Delta / cos(phi)


def test_delta_must_be_nonzero():
    with pytest.raises(ValueError, match="static_feedback_linearization.delta"):
        make_strategy("static_feedback_linearization", 1.0, {"delta": 0.0})


@pytest.mark.parametrize("curve,wheelbase,start", [("sinusoid", 1.0, (-0.2, -0.2, 1.0, 0.0)),
                                           ("circle", 0.1, (0.3, -0.3, 0.0, 0.0)),
                                           ("eight", 0.1, (-0.2, -0.2, 0.0, 0.0))])
def test_output_converges_exponentially_and_state_follows(curve, wheelbase, start):
    strategy = make_strategy("static_feedback_linearization", wheelbase, {"delta": 0.5, "k_p1": 2.0, "k_p2": 3.0})
    rows = closed_loop(strategy, wheelbase, start, make_curve(curve), 10.0)
    e0 = abs(rows[0][2].diagnostics["ez1"]) + 1e-9
    d1 = rows[1000][2].diagnostics  # t = 1 s: ez1 decays like exp(-2 t)
    assert abs(d1["ez1"]) == pytest.approx(e0 * math.exp(-2.0), rel=0.05, abs=2e-3)
    d = rows[-1][2].diagnostics
    assert math.hypot(d["ez1"], d["ez2"]) < 3e-3  # O(dt) lag of the held command
    assert math.hypot(d["ex"], d["ey"]) < 1e-2 and abs(d["etheta"]) < 1e-2  # internal dynamics settle


@settings(max_examples=150, deadline=None)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), theta=st.floats(-7, 7), phi=st.floats(-1.5707963, 1.5707963),
       curve=st.sampled_from(["line", "circle", "sinusoid", "eight", "cusp"]), t=st.floats(0, 20),
       delta=st.sampled_from([-0.5, 0.1, 1.0]))
def test_commands_are_always_finite(x, y, theta, phi, curve, t, delta):
    s = make_strategy("static_feedback_linearization", 0.3, {"delta": delta})
    out = s.safe_command(t, (x, y, theta, phi), make_curve(curve))
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)
