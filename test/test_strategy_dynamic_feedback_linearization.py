"""Dynamic feedback linearisation (42)-(44), Proposition 1 (n = 4), (51)-(52): Figs. 9-19."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from car_control.chained import from_chained
from car_control.curves import make_curve
from car_control.reference.flat_output import car_reference
from car_control.strategies import make_strategy
from closed_loop_helpers import closed_loop

FIG_START = from_chained(-2.0, 0.0, math.pi, -1.0, 1.0)
FIG09 = {"form": "chained", "xi_init": "xi0", "xi0": [1.0, 0.0], "k_a": 15.0, "k_v": 75.0, "k_p": 125.0}




def peaks(rows):
    return (max(abs(o.diagnostics["ey"]) for _, _, o in rows), max(abs(o.drive_velocity) for _, _, o in rows))


def test_general_form_gives_the_same_closed_loop_as_chained():
    curve = make_curve("sinusoid")
    a = closed_loop(make_strategy("dynamic_feedback_linearization", 1.0, FIG09), 1.0, FIG_START, curve, 3.0)
    b = closed_loop(make_strategy("dynamic_feedback_linearization", 1.0, {**FIG09, "form": "general"}), 1.0,
                    FIG_START, curve, 3.0)
    for (_, qa, oa), (_, qb, ob) in zip(a, b):
        assert qa == pytest.approx(qb, abs=1e-9)
        assert (oa.drive_velocity, oa.steering_rate) == pytest.approx((ob.drive_velocity, ob.steering_rate),
                                                                      rel=1e-9, abs=1e-9)


def test_fig09_against_fig05():
    """Chapter: the transient error peaks are about halved and v1 avoids the large initial value."""
    curve = make_curve("sinusoid")
    fig05 = closed_loop(make_strategy("approximate_linearization", 1.0), 1.0, FIG_START, curve, 6.0)
    fig09 = closed_loop(make_strategy("dynamic_feedback_linearization", 1.0, FIG09), 1.0, FIG_START, curve, 6.0)
    ey05, v05 = peaks(fig05)
    ey09, v09 = peaks(fig09)
    assert ey09 <= 0.75 * ey05   # measured 1.000 / 1.525 = 0.66
    assert v09 <= 0.3 * v05      # measured 4.69 / 36.27 = 0.13
    d = fig09[-1][2].diagnostics
    assert math.hypot(d["ex"], d["ey"]) < 2e-3
    # After convergence both reduce to the feedforward (21), (24).
    for (t, _, oa), (_, _, ob) in zip(fig05, fig09):
        if t > 4.5:
            assert oa.drive_velocity == pytest.approx(ob.drive_velocity, abs=0.01)
            assert oa.steering_rate == pytest.approx(ob.steering_rate, abs=0.15)


def test_exact_reproduction_from_the_reference_initial_state():
    """Started on the reference with xi from (44), the errors stay at (nearly) zero."""
    wheelbase, curve = 1.0, make_curve("sinusoid")
    ref0 = car_reference(curve.sample(0.0), wheelbase)
    rows = closed_loop(make_strategy("dynamic_feedback_linearization", wheelbase), wheelbase, ref0[:4], curve, 3.0)
    assert max(math.hypot(o.diagnostics["ex"], o.diagnostics["ey"]) for _, _, o in rows) < 2e-3


@pytest.mark.parametrize("curve,params,start,duration", [
    ("circle", {}, (0.0, -0.5, 0.0, 0.0), 8.0),           # fig12 scenario
    ("eight", {}, (-0.2, -0.2, 0.0, 0.0), 8.0),            # fig16 scenario
    ("circle", {"radius": 0.5, "angular_velocity": -1.0}, (0.3, 0.3, 1.0, 0.2), 8.0)])
def test_car_form_converges(curve, params, start, duration):
    wheelbase = 0.1
    strategy = make_strategy("dynamic_feedback_linearization", wheelbase, {"form": "car"})
    rows = closed_loop(strategy, wheelbase, start, make_curve(curve, params), duration)
    d = rows[-1][2].diagnostics
    assert math.hypot(d["ex"], d["ey"]) < 1e-3 and abs(d["etheta"]) < 1e-2 and abs(d["ephi"]) < 1e-2
    t_conv = max(t for t, _, o in rows if math.hypot(o.diagnostics["ex"], o.diagnostics["ey"]) >= 0.01)
    assert t_conv < 4.0


def test_car_form_backward_and_decoupling():
    wheelbase = 0.1
    rows = closed_loop(make_strategy("dynamic_feedback_linearization", wheelbase, {"form": "car"}), wheelbase,
                       (0.0, -0.5, math.pi, 0.0), make_curve("circle", None, "backward"), 6.0)
    assert max(abs(o.diagnostics["ex"]) for _, _, o in rows) < 1e-3  # x channel starts matched: decoupled
    assert rows[-1][2].drive_velocity == pytest.approx(-1.0, abs=1e-3)
    assert abs(rows[-1][2].diagnostics["ey"]) < 1e-3


def test_compensator_threshold_reset_and_reset():
    s = make_strategy("dynamic_feedback_linearization", 1.0, {"xi_init": "xi0", "xi0": [0.0, 0.0],
                                                               "xi1_threshold": 0.1})
    out = s.safe_command(0.0, (0.0, 0.0, 0.0, 0.0), make_curve("sinusoid"))
    assert "xi1_reset" in out.guard and s.compensator_state[0] == pytest.approx(0.1)
    assert math.isfinite(out.steering_rate)
    s2 = make_strategy("dynamic_feedback_linearization", 1.0, {"xi_init": "xi0", "xi0": [-0.01, 0.0],
                                                                "xi1_reset": "reference"})
    s2.safe_command(0.0, (0.0, 0.0, 0.0, 0.0), make_curve("sinusoid"))
    assert s2.compensator_state[0] == pytest.approx(1.0)  # reset to u_d1
    s.reset()
    assert s.compensator_state is None


def test_compensator_integrates_exactly_over_the_elapsed_time():
    s = make_strategy("dynamic_feedback_linearization", 1.0)
    ref, state = make_curve("sinusoid"), (0.0, -0.1, 1.0, 0.0)
    out = s.safe_command(0.0, state, ref)
    xi1, xi2 = s.compensator_state
    r1 = out.diagnostics["r1"]
    s.safe_command(0.01, state, ref)
    assert s.compensator_state == pytest.approx((xi1 + xi2 * 0.01 + r1 * 0.01 ** 2 / 2, xi2 + r1 * 0.01))
    s.safe_command(0.01, state, ref)  # same time: no integration
    assert s.compensator_state == pytest.approx((xi1 + xi2 * 0.01 + r1 * 0.01 ** 2 / 2, xi2 + r1 * 0.01))


def test_bad_gains():
    with pytest.raises(ValueError, match="dynamic_feedback_linearization.form"):
        make_strategy("dynamic_feedback_linearization", 1.0, {"form": "polar"})
    with pytest.raises(ValueError, match="xi0"):
        make_strategy("dynamic_feedback_linearization", 1.0, {"xi0": [1.0]})


@settings(max_examples=120, deadline=None)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), theta=st.floats(-7, 7), phi=st.floats(-1.5707963, 1.5707963),
       curve=st.sampled_from(["line", "circle", "sinusoid", "eight", "cusp"]), t=st.floats(0, 20),
       form=st.sampled_from(["chained", "car", "general"]), backward=st.booleans(),
       xi0=st.tuples(st.floats(-3, 3), st.floats(-3, 3)))
def test_commands_are_always_finite(x, y, theta, phi, curve, t, form, backward, xi0):
    s = make_strategy("dynamic_feedback_linearization", 0.2, {"form": form, "xi_init": "xi0", "xi0": list(xi0)})
    ref = make_curve(curve, None, "backward" if backward else "forward")
    for k in range(3):
        out = s.safe_command(t + 0.01 * k, (x, y, theta, phi), ref)
        assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)
