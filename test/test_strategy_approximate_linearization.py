"""Approximate linearisation (28)-(30): Figs. 5-7 and robustness."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from car_control.chained import from_chained
from car_control.curves import make_curve
from car_control.reference.flat_output import car_reference
from car_control.strategies import make_strategy
from car_control.strategies.approximate_linearization import eigenvalue_gains
from closed_loop_helpers import closed_loop

FIG05_START = from_chained(-2.0, 0.0, math.pi, -1.0, 1.0)


def test_gains_of_the_chapter():
    assert eigenvalue_gains(5, 5, 5, 1) == (5, 15, 75, 125)
    s = make_strategy("approximate_linearization", 1.0)
    assert s.reference_kind.value == "trajectory"
    with pytest.raises(ValueError, match="approximate_linearization.zeta"):
        make_strategy("approximate_linearization", 1.0, {"zeta": 0})
    with pytest.raises(ValueError, match="variant"):
        make_strategy("approximate_linearization", 1.0, {"variant": "x"})


def test_fig05_converges_and_then_inputs_are_the_feedforward():
    curve = make_curve("sinusoid")
    rows = closed_loop(make_strategy("approximate_linearization", 1.0), 1.0, FIG05_START, curve, 6.0)
    err = [math.hypot(o.diagnostics["ex"], o.diagnostics["ey"]) for _, _, o in rows]
    last_big = max(t for (t, _, _), e in zip(rows, err) if e >= 0.01)
    assert last_big < 3.0  # chapter: about 2.5 s; measured 2.15 s
    assert max(abs(o.diagnostics["ey"]) for _, _, o in rows) > 1.2  # the transient overshoots
    assert max(abs(o.drive_velocity) for _, _, o in rows) > 30  # large initial v1 (Fig. 7)
    # After convergence the inputs are the feedforward (21), (24), up to the O(dt) lag of the hold.
    for t, _, o in rows:
        if t > 4.0:
            ff = car_reference(curve.sample(t), 1.0)
            assert o.drive_velocity == pytest.approx(ff.v1, abs=0.01)
            assert o.steering_rate == pytest.approx(ff.v2, abs=0.1)
    assert all(o.guard == "" for _, _, o in rows)


@pytest.mark.parametrize("start", [(-1.0, 0.5, 0.3, 0.0), (0.5, -0.5, -0.4, 0.2), (-0.5, 1.0, 1.0, -0.3)])
def test_converges_from_other_starts(start):
    rows = closed_loop(make_strategy("approximate_linearization", 1.0), 1.0, start, make_curve("sinusoid"), 6.0)
    d = rows[-1][2].diagnostics
    assert math.hypot(d["ex"], d["ey"]) < 5e-3 and abs(d["etheta"]) < 5e-3


def test_input_scaled_variant_tracks_backward_line():
    strategy = make_strategy("approximate_linearization", 1.0, {"variant": "input_scaled", "alpha": 2.0})
    rows = closed_loop(strategy, 1.0, (0.5, 0.3, math.pi, 0.0), make_curve("line", None, "backward"), 8.0, 0.002)
    d = rows[-1][2].diagnostics
    assert math.hypot(d["ex"], d["ey"]) < 5e-3
    assert rows[-1][2].drive_velocity == pytest.approx(-1.0, abs=0.01)


def test_singular_heading_is_guarded():
    s = make_strategy("approximate_linearization", 1.0)
    out = s.safe_command(0.0, (0.0, 0.0, math.pi / 2, 0.0), make_curve("sinusoid"))
    assert "chained_singularity" in out.guard
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)
    out = s.safe_command(math.pi / 2, (0.0, 0.0, 0.0, 0.0), make_curve("circle"))  # reference at theta_d = pi/2
    assert "reference_chained_singularity" in out.guard and math.isfinite(out.steering_rate)


@settings(max_examples=150, deadline=None)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), theta=st.floats(-7, 7), phi=st.floats(-1.56, 1.56),
       curve=st.sampled_from(["line", "circle", "sinusoid", "eight", "cusp"]), t=st.floats(0, 20),
       variant=st.sampled_from(["eigenvalue", "input_scaled"]), backward=st.booleans())
def test_commands_are_always_finite(x, y, theta, phi, curve, t, variant, backward):
    s = make_strategy("approximate_linearization", 0.5, {"variant": variant})
    ref = make_curve(curve, None, "backward" if backward else "forward")
    out = s.safe_command(t, (x, y, theta, phi), ref)
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)
