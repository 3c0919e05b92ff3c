"""Smooth time-varying feedback, Sect. 4.1: (73), (67), heat functions, Propositions 2 and 3."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from car_control.reference.kinds import ReferenceKind
from car_control.reference.path import SampledPath
from car_control.reference.types import Goal
from car_control.strategies import make_strategy
from car_tools.scenario import load_scenario
from closed_loop_helpers import closed_loop

NAME = "smooth_time_varying"


def scenario_strategy(name):
    sc = load_scenario(name)
    return sc, make_strategy(sc.strategy.name, sc.vehicle.wheelbase, sc.strategy.gains)


def test_defaults_are_the_chapter_values_and_reference_kind_follows_the_task():
    s = make_strategy(NAME, 1.0)
    g = s.gains
    assert (g.k1, g.k2, g.k_w2, g.k_u1) == pytest.approx((1 / 3, 8 / 3, 3.0, 10.0))
    assert g.a == (40.0, 20.0, 20.0) and g.beta == (1.0, 2.0, 3.0) and g.heat == "eta2"
    assert s.reference_kind == ReferenceKind.GOAL
    assert make_strategy(NAME, 1.0, {"task": "path"}).reference_kind == ReferenceKind.PATH
    with pytest.raises(ValueError, match="beta"):
        make_strategy(NAME, 1.0, {"beta": [1.0, 1.0, 2.0]})
    with pytest.raises(ValueError, match="heat"):
        make_strategy(NAME, 1.0, {"heat": "eta9"})


def test_law_73_and_heat_functions():
    s = make_strategy(NAME, 1.0)
    u1, chi = 0.7, (0.2, -0.1, 0.3)
    k1, k2, kw = 1 / 3, 8 / 3, 3.0
    z4 = k1 * chi[0] + chi[2]
    # (73) equals w2 = -k_w2 |u1| z4 with w2 = (k1 + k2) u1 z3 + u2
    u2 = s.steering_input(u1, *chi)
    assert (k1 + k2) * u1 * chi[1] + u2 == pytest.approx(-kw * abs(u1) * z4)
    t = 0.9
    z = s.skew_coordinates(*chi)
    eta2 = 40 * math.sin(t) * z[0] + 20 * math.sin(2 * t) * z[1] + 20 * math.sin(3 * t) * z[2]
    assert s.heat(t, *z) == pytest.approx(eta2)
    e1 = make_strategy(NAME, 1.0, {"heat": "eta1"})
    assert e1.heat(t, *z) == pytest.approx(sum(v * v for v in z) * math.sin(t))
    e3 = make_strategy(NAME, 1.0, {"heat": "eta3", "b": [2.0, 1.0, 0.5]})
    expected = sum(a * (math.exp(b * zj) - 1) / (math.exp(b * zj) + 1) * math.sin(bt * t)
                   for a, b, bt, zj in zip((40, 20, 20), (2.0, 1.0, 0.5), (1, 2, 3), z))
    assert e3.heat(t, *z) == pytest.approx(expected)
    e4 = make_strategy(NAME, 1.0, {"heat": "eta4"})
    assert e4.heat(t, *z) == pytest.approx(20 * math.sin(t))
    assert e4.heat(t, 0.01, 0.01, 0.01) == 0.0
    for heat in ("eta1", "eta2", "eta3", "eta4"):  # C1: eta(0, t) = 0
        assert make_strategy(NAME, 1.0, {"heat": heat}).heat(t, 0.0, 0.0, 0.0) == 0.0


def test_fig27_eta4_practical_convergence():
    sc, s = scenario_strategy("fig27_smooth_tv_eta4")
    log = closed_loop(s, 1.0, sc.initial_state, Goal(), sc.duration, 0.001)
    final = log.final_state
    x, y, theta, phi = final
    last_move = max(t for t, _, out in log if abs(out.drive_velocity) > 1e-3)
    print(f"fig27: stops moving (|v1| < 1e-3) at {last_move:.2f} s; final cartesian error "
          f"{math.hypot(x, y):.4f} m (x {x:.2e}, y {y:.4f}), theta {theta:.4f} rad, phi {phi:.4f} rad "
          "(chapter: ~17 s, 3.35e-2 m in y only, 2.5e-3, 5.5e-3)")
    assert last_move < 20.0
    assert math.hypot(x, y) <= 0.05 and abs(x) < 1e-3
    assert abs(theta) <= 0.02 and abs(phi) <= 0.02


def test_fig20_eta2_converges_and_lyapunov_never_increases():
    sc, s = scenario_strategy("fig20_smooth_tv_eta2")
    log = closed_loop(s, 1.0, sc.initial_state, Goal(), 30.0, 0.005)
    final = log.final_state
    v = [out.diagnostics["lyapunov"] for _, _, out in log]
    print(f"fig20 after 30 s: state {tuple(round(q, 4) for q in final)}, V {v[0]:.3g} -> {v[-1]:.3g}")
    assert v[-1] < 3e-3 * v[0]
    assert max(b - a for a, b in zip(v, v[1:])) <= 1e-9  # Prop. 2 holds for any u1, hence also here
    assert math.hypot(final[0], final[1]) < 1.0 and abs(final[2]) < 0.1


def test_path_task_lyapunov_never_increases_with_u1_changing_sign():
    a = np.linspace(0, 2 * math.pi, 629)
    path = SampledPath.from_points(5 * np.cos(a), 5 * np.sin(a))
    s = make_strategy(NAME, 1.0, {"task": "path", "path_speed": 0.2, "path_speed_amplitude": 1.0})
    log = closed_loop(s, 1.0, (5.5, 0.0, math.pi / 2 + 0.3, 0.0), path, 30.0, 0.005)
    u1 = [out.diagnostics["u1"] for _, _, out in log]
    assert min(u1) < -0.5 and max(u1) > 0.5  # u1 really changes sign
    v = [out.diagnostics["lyapunov"] for _, _, out in log]
    worst = max(b - a for a, b in zip(v, v[1:]))
    print(f"path task: V {v[0]:.3g} -> {v[-1]:.3g}, largest one-step increase {worst:.2e}")
    assert worst <= 1e-8
    assert v[-1] < 1e-2 * v[0]


def test_goal_not_at_origin_is_the_same_motion_in_its_frame():
    goal = Goal(2.0, -1.0, 0.6)
    c, s_ = math.cos(goal.theta), math.sin(goal.theta)
    start_local = (0.0, -2.0, 0.1, 0.0)
    start = (goal.x + c * start_local[0] - s_ * start_local[1], goal.y + s_ * start_local[0] + c * start_local[1],
             goal.theta + start_local[2], 0.0)
    gains = {"heat": "eta4", "k_u1": 5.0}
    final_local = closed_loop(make_strategy(NAME, 1.0, gains), 1.0, start_local, Goal(), 10, 0.002).final_state
    final = closed_loop(make_strategy(NAME, 1.0, gains), 1.0, start, goal, 10, 0.002).final_state
    dx, dy = final[0] - goal.x, final[1] - goal.y
    assert (c * dx + s_ * dy, -s_ * dx + c * dy, final[2] - goal.theta) == pytest.approx(final_local[:3], abs=1e-6)


def test_chained_singularity_is_guarded():
    out = make_strategy(NAME, 1.0).command(0.5, (1.0, 1.0, math.pi / 2, 0.2), Goal())
    assert out.guard == "chained_singularity"
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)


@settings(max_examples=150, deadline=None)
@given(state=st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-7, 7), st.floats(-1.55, 1.55)),
       goal=st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-4, 4)), t=st.floats(0, 100),
       heat=st.sampled_from(["eta1", "eta2", "eta3", "eta4"]))
def test_commands_always_finite(state, goal, t, heat):
    out = make_strategy(NAME, 1.0, {"heat": heat}).command(t, state, Goal(*goal))
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)
    assert math.isfinite(out.diagnostics["lyapunov"])
