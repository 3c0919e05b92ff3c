"""Linear time-varying MPC (car_control/strategies/mpc.py, its QP in _mpc_qp.py): the QP's solution at
known states (a straight line with zero error, the steady state on a circle), its constraints far
off the path, warm against cold solves, the fallback of a failed solve, replanning and reset, reverse
driving and a cusp, and the shipped circle scenario (headless, in-process)."""
from __future__ import annotations

import math
import statistics

import numpy as np
import pytest

from car_control.reference.kinds import ReferenceKind
from car_control.reference.path import PathSequence
from car_control.strategies import make_strategy
from car_control.strategies._mpc_qp import QpSolution, QpWeights, SteeringQp, jacobians, step
from car_tools.headless import simulate
from car_tools.scenario import load_scenario
from closed_loop_helpers import circle_path, closed_loop, line_path

NAME = "mpc"
RADIUS = 3.0  # m
WHEELBASE = 1.0  # m






def plan_of(law) -> np.ndarray:
    return np.asarray(law._plan)


# ---------------------------------------------------------------------------- declaration, gains
def test_declares_rear_axle_path_and_the_seed_defaults():
    law = make_strategy(NAME, WHEELBASE)
    g = law.gains
    assert law.reference_kind == ReferenceKind.PATH and law.steered_point == "rear_axle"
    assert (g.horizon, g.step) == (5, 0.2)
    assert (g.q_longitudinal, g.q_lateral, g.q_heading) == (1.0, 1.0, 0.5)
    assert g.max_steer == pytest.approx(math.radians(45)) and g.max_steer_rate == pytest.approx(math.radians(30))


@pytest.mark.parametrize("gains, name", [({"horizon": 0}, "horizon"), ({"horizon": 2.5}, "horizon"),
                                         ({"step": 0.0}, "step"), ({"path_speed": 0.0}, "path_speed"),
                                         ({"max_steer": 2.0}, "max_steer"), ({"max_steer_rate": 0.0}, "max_steer_rate"),
                                         ({"r_steer": 0.0}, "r_steer"), ({"replan_period": -0.1}, "replan_period"),
                                         ({"linearization": "nominal"}, "linearization"),
                                         ({"q_lat": 1.0}, "q_lat")])
def test_bad_gains_are_refused_by_name(gains, name):
    with pytest.raises(ValueError, match=f"{NAME}.{name}"):
        make_strategy(NAME, WHEELBASE, gains)


# ---------------------------------------------------------------------------- the model
def test_the_midpoint_step_is_exact_in_heading_and_direction_on_a_circle():
    """For a constant delta the car runs on a circle of radius l / tan(delta): after one step of arc
    h the heading has turned by h tan(delta)/l and the chord points at the mean heading."""
    delta, h = math.atan(WHEELBASE / RADIUS), 0.2
    z1 = step(np.array([0.0, 0.0, 0.0]), delta, h, WHEELBASE)
    turn = h / RADIUS
    exact = np.array([RADIUS * math.sin(turn), RADIUS * (1 - math.cos(turn)), turn])
    assert z1[2] == pytest.approx(turn, abs=1e-15)
    assert math.atan2(z1[1], z1[0]) == pytest.approx(math.atan2(exact[1], exact[0]), abs=1e-15)
    assert np.linalg.norm(z1[:2] - exact[:2]) == pytest.approx(h * turn ** 2 / 24, rel=1e-2)


def test_the_jacobians_match_finite_differences():
    z, delta, h, eps = np.array([0.3, -0.2, 0.7]), 0.4, 0.25, 1e-6
    a, b = jacobians(z, delta, h, WHEELBASE)
    for j in range(3):
        dz = np.zeros(3)
        dz[j] = eps
        fd = (step(z + dz, delta, h, WHEELBASE) - step(z - dz, delta, h, WHEELBASE)) / (2 * eps)
        assert np.allclose(a[:, j], fd, atol=1e-8)
    fd = (step(z, delta + eps, h, WHEELBASE) - step(z, delta - eps, h, WHEELBASE)) / (2 * eps)
    assert np.allclose(b, fd, atol=1e-8)


# ---------------------------------------------------------------------------- known solutions
@pytest.mark.parametrize("linearization", ["reference", "previous"])
@pytest.mark.parametrize("speed", [1.0, -1.0])
def test_on_a_straight_line_with_zero_error_the_plan_is_straight(linearization, speed):
    law = make_strategy(NAME, WHEELBASE, {"path_speed": speed, "linearization": linearization})
    out = law.command(0.0, (1.0, 0.0, 0.0, 0.0), line_path())
    assert law._last.ok and law._last.status == "solved"
    assert np.max(np.abs(plan_of(law))) < 1e-7
    assert out.drive_velocity == speed
    assert abs(out.steering_rate) < 1e-5 and out.guard == ""


@pytest.mark.parametrize("linearization", ["reference", "previous"])
@pytest.mark.parametrize("speed", [1.0, 0.5, -1.0])
def test_on_the_circle_the_steady_state_is_atan_l_over_r(linearization, speed):
    """On the circle, tangent to it and steered at phi = atan(l/R): the optimal plan keeps
    delta = atan(l/R) over the whole horizon (zero error and zero input rate cost)."""
    steady = math.atan(WHEELBASE / RADIUS)
    law = make_strategy(NAME, WHEELBASE, {"path_speed": speed, "linearization": linearization})
    out = law.command(0.0, (0.0, 0.0, 0.0, steady), circle_path())
    assert np.allclose(plan_of(law), steady, atol=1e-5)
    assert abs(out.steering_rate) < 1e-3
    assert out.drive_velocity == speed


def test_pointing_against_the_path_the_car_reverses_onto_it():
    """Heading pi on the counter-clockwise circle at the origin: v1 = -path_speed and
    delta = -atan(l/R) (theta' = v1 tan(delta)/l = +1/R v, the path's turning)."""
    steady = math.atan(WHEELBASE / RADIUS)
    law = make_strategy(NAME, WHEELBASE)
    out = law.command(0.0, (0.0, 0.0, math.pi, -steady), circle_path())
    assert out.drive_velocity == -1.0 and out.diagnostics["orientation"] == -1.0
    assert np.allclose(plan_of(law), -steady, atol=1e-5)


# ---------------------------------------------------------------------------- constraints
@pytest.mark.parametrize("state", [(0.0, -2.0, 0.0, 0.0), (0.0, 1.5, 0.0, -0.5), (-1.0, -1.0, 1.5, 0.7),
                                   (4.0, 0.0, -1.0, 1.2)])
def test_the_plan_respects_the_steering_bounds_far_off_the_path(state):
    law = make_strategy(NAME, WHEELBASE)
    g = law.gains
    law.command(0.0, state, circle_path())
    plan = plan_of(law)
    tol = 1e-6
    previous = np.clip(state[3], -g.max_steer, g.max_steer)
    increments = np.diff(np.concatenate([[previous], plan]))
    assert np.all(np.abs(plan) <= g.max_steer + tol)
    assert np.all(np.abs(increments) <= g.max_steer_rate * g.step + tol)
    # far off, the rate bound is what limits the plan: it is active somewhere
    assert np.max(np.abs(increments)) == pytest.approx(g.max_steer_rate * g.step, abs=1e-5)


def test_in_closed_loop_the_commanded_angle_stays_within_its_rate_bound():
    """From 1.5 m off the circle, replanning every 50 ms: the commanded delta stays within
    max_steer, and each change of it is at most max_steer_rate times the time since the last one."""
    law = make_strategy(NAME, WHEELBASE)
    g = law.gains
    rows = closed_loop(law, WHEELBASE, (0.0, -1.5, 0.0, 0.0), circle_path(), 8.0)
    deltas = [(t, out.diagnostics["delta"]) for t, _, out in rows]
    assert max(abs(d) for _, d in deltas) <= g.max_steer + 1e-9
    t_change, value, biggest = 0.0, 0.0, 0.0  # the first solve starts from the measured phi = 0
    for t, d in deltas:
        if d != value:
            assert abs(d - value) <= g.max_steer_rate * (t - t_change if t > 0 else g.step) + 1e-6, t
            biggest = max(biggest, abs(d - value))
            t_change, value = t, d
    assert biggest > 0.5 * g.max_steer_rate * g.replan_period  # the bound was reached, not idle


# ---------------------------------------------------------------------------- warm start, solver
def _problem(qp: SteeringQp, offset: float, phi: float):
    """A QP on a straight reference along x at 1 m/s, the car ``offset`` m beside it."""
    n, dt = qp.w.horizon, qp.w.dt
    refs = np.array([[k * dt, 0.0, 0.0] for k in range(n + 1)])
    ref_deltas = np.zeros(n)
    z0 = np.array([0.0, offset, 0.1 * offset])
    return dict(z0=z0, delta_prev=phi, tau=dt, speed=1.0, ref_states=refs, ref_deltas=ref_deltas,
                bar_states=refs[:n], bar_deltas=ref_deltas)


def test_a_warm_started_solve_equals_a_cold_one():
    weights = QpWeights(8, 0.2, 1.0, 1.0, 0.5, 0.01, 1.0, math.radians(45), math.radians(30))
    warm = SteeringQp(weights, WHEELBASE)
    solver = None
    for offset, phi in [(0.5, 0.0), (0.3, -0.05), (-0.2, 0.1), (0.05, 0.02)]:
        warm.solve(**_problem(warm, offset, phi))
        solver = solver or warm._solver
        assert warm._solver is solver  # updated, not set up again
    final = _problem(warm, 0.1, 0.0)
    a = warm.solve(**final)
    b = SteeringQp(weights, WHEELBASE).solve(**final)
    assert a.ok and b.ok
    assert np.allclose(a.deltas, b.deltas, atol=1e-6) and np.allclose(a.states, b.states, atol=1e-6)
    print(f"warm {a.iterations} iterations, cold {b.iterations}")


def test_reset_drops_the_warm_start_and_the_plan():
    path = circle_path()
    law = make_strategy(NAME, WHEELBASE)
    for k in range(300):
        law.command(0.001 * k, (0.0, -0.3 + 0.001 * k, 0.0, 0.0), path)
    law.reset()
    assert law._qp._solver is None and law._plan is None
    state = (0.2, -0.1, 0.1, 0.05)
    again = law.command(1.0, state, path)
    fresh = make_strategy(NAME, WHEELBASE).command(1.0, state, path)
    assert (again.drive_velocity, again.steering_rate) == (fresh.drive_velocity, fresh.steering_rate)


def test_it_replans_every_replan_period_and_holds_the_plan_between():
    law = make_strategy(NAME, WHEELBASE, {"replan_period": 0.05})
    rows = closed_loop(law, WHEELBASE, (0.0, -0.5, 0.0, 0.0), circle_path(), 1.0)
    replanned = [t for t, _, out in rows if out.diagnostics["replanned"] == 1.0]
    assert replanned == pytest.approx([0.05 * k for k in range(20)], abs=1e-9)
    assert rows[-1][2].diagnostics["solves"] == 20.0
    assert rows[-1][2].diagnostics["osqp_status"] == "solved"
    assert rows[-1][2].diagnostics["solve_time_ms"] > 0.0


def _failing(law):
    def solve(*args, **kwargs):
        n = law.gains.horizon
        return QpSolution(np.full(n, np.nan), np.full((n, 3), np.nan), "maximum iterations reached", False, 4000, 1.0)
    return solve


def test_a_failed_solve_falls_back_to_the_feedforward_then_the_previous_plan():
    path = circle_path()
    law = make_strategy(NAME, WHEELBASE)
    good_solve = law._qp.solve
    law._qp.solve = _failing(law)
    out = law.command(0.0, (0.0, -0.2, 0.0, 0.0), path)  # no plan yet: delta = atan(l kappa)
    assert out.guard == "mpc_fallback_feedforward"
    assert out.diagnostics["delta"] == pytest.approx(math.atan(WHEELBASE / RADIUS), abs=1e-6)
    assert out.diagnostics["osqp_status"] == "maximum iterations reached"
    assert math.isfinite(out.steering_rate)
    law._qp.solve = good_solve
    ok = law.command(0.05, (0.05, -0.2, 0.0, 0.0), path)
    assert ok.guard == "" and law._last.ok
    plan, t_plan = plan_of(law).copy(), law._t_plan
    law._qp.solve = _failing(law)
    kept = law.command(0.25, (0.25, -0.19, 0.02, 0.1), path)  # keeps executing the previous plan
    assert kept.guard == "mpc_fallback_previous_plan"
    assert kept.diagnostics["delta"] == plan[int((0.25 - t_plan) / 0.2 + 1e-9)]


def test_a_solve_stopped_by_the_iteration_limit_is_a_failure_and_leaves_no_warm_start():
    weights = QpWeights(5, 0.2, 1.0, 1.0, 0.5, 0.01, 1.0, math.radians(45), math.radians(30))
    qp = SteeringQp(weights, WHEELBASE)
    qp.SETTINGS = {**SteeringQp.SETTINGS, "max_iter": 1, "polishing": False}
    sol = qp.solve(**_problem(qp, 0.5, 0.0))
    assert not sol.ok and sol.status == "maximum iterations reached"
    assert np.all(np.isnan(sol.deltas)) and qp._solver is None


# ---------------------------------------------------------------------------- cusps
def test_a_path_with_a_cusp_is_followed_forwards_then_backwards():
    """Out along the x axis to x = 3 m and back along the same line: the car drives forwards, then,
    on the segment after the cusp, backwards (v1 < 0), and ends near the start."""
    xs = np.concatenate([np.linspace(0.0, 3.0, 61), np.linspace(2.95, 0.0, 60)])
    path = PathSequence.from_points(xs, np.zeros_like(xs))
    law = make_strategy(NAME, WHEELBASE)
    rows = closed_loop(law, WHEELBASE, (0.0, 0.05, 0.0, 0.0), path, 5.5)
    v1 = [out.drive_velocity for _, _, out in rows]
    assert v1[0] == 1.0 and v1[-1] == -1.0
    x, y = rows.final_state[:2]
    assert abs(y) < 0.02 and x < 1.0


# ---------------------------------------------------------------------------- the shipped scenario
def test_the_ideal_circle_scenario_ends_on_the_circle():
    sc = load_scenario("path_circle_mpc")
    sampled: list = []
    arrays, guards, last, _ = simulate(sc, diagnostics=sampled)
    tail = arrays["t"] >= arrays["t"][-1] - 10.0
    radial = np.hypot(arrays["x"][tail], arrays["y"][tail] - RADIUS) - RADIUS
    rms = float(np.sqrt(np.mean(radial ** 2)))
    times = [d["solve_time_ms"] for _, d in sampled if d.get("replanned") == 1.0]
    print(f"path_circle_mpc: rear-axle RMS distance to the circle over the last 10 s = {rms:.3e} m; "
          f"solve time (sampled solves) median {statistics.median(times):.3f} ms, "
          f"max over the run {last['solve_time_max_ms']:.3f} ms, {last['solves']:.0f} solves")
    assert rms < 0.02
    assert arrays["phi"][-1] == pytest.approx(math.atan(1.0 / RADIUS), abs=1e-3)
    assert not guards
    assert last["osqp_status"] == "solved"
