"""trailer_time_varying_parking: (85)-(88) on the (2, N + 4) chained form of the car with trailers.

Closed loops use car_sim.trailers.trailer_rk4 (control period 0.01 s, 4 RK4 substeps) and
Strategy.safe_command; the run of ``trailer1_park`` (config/scenarios/trailer1_park.yaml) is repeated
here in that pure loop.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from car_control.chained_general import integrate_chained
from car_control.reference.types import Goal
from car_control.strategies import make_strategy
from car_control.strategies._hitch import RECOVERY_SPEED, RECOVERY_STEERING_GAIN, heading_rates
from car_control.strategies.nonsmooth_time_varying import sampled_gain
from car_control.trailer_chained import GoalFrame, chained_point
from trailer_loop_helpers import first_time_within, trailer_closed_loop

NAME = "trailer_time_varying_parking"
SCENARIO = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "trailer1_park.yaml"


def scenario() -> dict:
    with open(SCENARIO) as fh:
        return yaml.safe_load(fh)


def test_trailer1_park_ends_within_5_cm_and_0_05_rad_without_jackknifing():
    sc = scenario()
    veh = sc["vehicle"]
    lengths = tuple(veh["trailers"])
    law = make_strategy(NAME, veh["wheelbase"], sc["strategy"]["gains"], lengths)
    goal = Goal(*sc["reference"]["goal"])
    run = trailer_closed_loop(law, veh["wheelbase"], lengths, sc["initial_state"], goal, sc["duration"],
                              sc["control_period"], veh.get("substeps", 4), keep_outputs=True)
    poses = run.last_axle_poses(lengths)
    position = np.hypot(poses[:, 0] - goal.x, poses[:, 1] - goal.y)
    heading = np.abs(poses[:, 2] - goal.theta)
    settle = first_time_within(run.t, np.maximum(position / 0.05, heading / 0.05), 1.0)
    max_beta = run.max_hitch(lengths)
    final = run.final
    print(f"\ntrailer1_park (pure loop, dt {sc['control_period']} s): within 5 cm and 0.05 rad from "
          f"t = {settle:.1f} s; "
          f"final last-axle error {position[-1]:.2e} m, {heading[-1]:.2e} rad, phi {final[3]:.1e} rad, "
          f"beta {final[2] - final[4]:.1e} rad; peak |v1| {np.abs(run.v1).max():.2f} m/s, "
          f"|v2| {np.abs(run.v2).max():.2f} rad/s; max |beta| {max_beta:.3f} rad; "
          f"last axle x in [{poses[:, 0].min():.2f}, {poses[:, 0].max():.2f}] m; guards {run.guard_counts()}")
    assert position[-1] < 0.05 and heading[-1] < 0.05
    assert math.isfinite(settle) and settle < sc["duration"]
    assert max_beta < law.gains.hitch_limit < math.pi / 2      # the guard never had to act
    assert run.guard_counts() == {}
    # u1 = k f changes sign only where f = 0: k is sampled at multiples of T = 2 pi / w
    period = 2 * math.pi / law.gains.omega
    assert all(abs(ts / period - round(ts / period)) < 1e-6 for ts in law.sample_times)
    k = np.array([o.diagnostics["k"] for o in run.outputs])
    changes = np.nonzero(k[1:] != k[:-1])[0] + 1
    for i in changes:
        assert abs(run.t[i] / period - round(run.t[i] / period)) < 1e-6, run.t[i]
    reversals = changes[np.sign(k[changes]) != np.sign(k[changes - 1])]
    assert len(reversals) >= 3
    # ... where the references (83) ask for x2 = .. = x4 = 0: the manoeuvre reverses with the trailer in line
    hitch_at_reversals = np.abs(run.states[reversals, 2] - run.states[reversals, 4])
    print(f"{len(reversals)} reversals, at t = {', '.join(f'{run.t[i]:.0f}' for i in reversals)} s; "
          f"largest |beta| there {hitch_at_reversals.max():.1e} rad")
    assert hitch_at_reversals.max() < 0.01


def test_the_law_stabilises_the_pure_2_5_chained_form():
    """The n = 5 recursion on (76) itself (no vehicle): X goes to 0 from a lateral offset."""
    law = make_strategy(NAME, 1.0, {}, (1.0,))
    g = law.gains
    x = [0.0, 0.0, 0.0, 0.0, 1.0]
    dt, k, interval = 0.01, None, None
    norms = []
    for step in range(int(60 / dt)):
        t = step * dt
        h = math.floor(t / law.period + 1e-9)
        if h != interval:
            k, interval = sampled_gain(x, law.beta, g.kappa, g.K), h
        fv = law.law.f_derivatives(t)
        u1 = k * fv[0]
        u2 = sum(gam * xj for gam, xj in zip(law.law.gammas(k, t, fv), x[1:]))
        x = integrate_chained(x, u1, u2, dt)
        norms.append(max(abs(v) for v in x))
    print(f"\npure (2,5) chain from x5 = 1: |X|_inf at 30 s {norms[2999]:.1e}, at 60 s {norms[-1]:.1e}")
    assert norms[-1] < 1e-2 * norms[2999] and norms[-1] < 1e-3


def test_the_first_command_is_the_chained_law_through_the_engine():
    """u1 = k f, u2 = Gamma . X2 mapped by the engine: chained_inputs of the command give them back."""
    law = make_strategy(NAME, 1.0, {}, (1.0,))
    state = (0.9, 0.7, 0.1, 0.05, 0.02)
    out = law.safe_command(1.3, state, Goal())
    point = chained_point(state, 1.0, (1.0,), GoalFrame())
    u1 = point.drive_gain * out.drive_velocity
    u2 = point.z2_drift * out.drive_velocity + point.z2_steer * out.steering_rate
    assert u1 == pytest.approx(out.diagnostics["u1"], rel=1e-12)
    assert u2 == pytest.approx(out.diagnostics["u2"], rel=1e-12)
    k = sampled_gain(point.z, law.beta, law.gains.kappa, law.gains.K)
    assert out.diagnostics["k"] == k and out.diagnostics["u1"] == pytest.approx(k * law.law.f_derivatives(1.3)[0])


def test_outside_the_chained_domain_it_stops_and_says_why():
    law = make_strategy(NAME, 1.0, {}, (1.0,))
    cases = {(0.0, 0.0, 1.56, 0.0, 1.56): "last_heading",     # trailer across the goal heading
             (0.0, 0.0, 0.0, 1.53, 0.0): "steering"}
    for state, problem in cases.items():
        out = law.safe_command(2.0, state, Goal())
        assert (out.drive_velocity, out.steering_rate) == (0.0, 0.0)
        assert out.guard == "chained_domain" and out.diagnostics["chained_problem"] == problem
    # a hitch angle out of the domain (beta = 1.56 rad): the hitch recovery, forward and straightening
    out = law.safe_command(2.0, (0.0, 0.0, 1.56, 0.2, 0.0), Goal())
    assert (out.drive_velocity, out.steering_rate, out.guard) == \
        (RECOVERY_SPEED, -RECOVERY_STEERING_GAIN * 0.2, "chained_domain hitch_limit")
    assert out.diagnostics["chained_problem"] == "hitch_1"


def test_the_hitch_limit_replaces_a_command_that_would_grow_the_hitch_angle_by_a_recovery():
    stopped = passed = 0
    for state in ((1.5, 1.2, 0.6, 0.3, 0.1), (-2.0, 0.5, 0.5, 0.0, 0.0), (-2.0, 0.5, -0.5, 0.0, 0.0)):
        beta = state[2] - state[4]   # +-0.5 rad
        free = make_strategy(NAME, 1.0, {"hitch_limit": 1.5}, (1.0,))      # k is sampled per state
        for t in np.arange(0.5, 6.0, 0.25):
            guarded = make_strategy(NAME, 1.0, {"hitch_limit": 0.4}, (1.0,))  # fresh: no recovery under way
            a, b = free.command(t, state, Goal()), guarded.command(t, state, Goal())
            rates = heading_rates(state, 1.0, (1.0,), a.drive_velocity)
            if beta * (rates[0] - rates[1]) > 0:
                assert (b.drive_velocity, b.steering_rate, b.guard) == \
                    (RECOVERY_SPEED, -RECOVERY_STEERING_GAIN * state[3], "hitch_limit")
                stopped += 1
            else:
                assert (b.drive_velocity, b.steering_rate) == (a.drive_velocity, a.steering_rate) and b.guard == ""
                passed += 1
    assert stopped and passed


def test_gains_and_references_are_checked():
    with pytest.raises(ValueError, match=r"trailer_time_varying_parking\.lambdas must be 5 numbers.*2 trailer"):
        make_strategy(NAME, 1.0, {}, (1.0, 0.8))
    make_strategy(NAME, 1.0, {"lambdas": [6.0] * 5}, (1.0, 0.8))
    with pytest.raises(ValueError, match="give trailers"):
        make_strategy(NAME, 1.0)
    with pytest.raises(ValueError, match=r"trailer_time_varying_parking\.hitch_limit"):
        make_strategy(NAME, 1.0, {"hitch_limit": 1.6}, (1.0,))
    with pytest.raises(ValueError, match=r"trailer_time_varying_parking\.K must be finite, > 0"):
        make_strategy(NAME, 1.0, {"K": 0.0}, (1.0,))
    with pytest.raises(TypeError, match="needs a Goal"):
        make_strategy(NAME, 1.0, {}, (1.0,)).command(0.0, (0, 0, 0, 0, 0), object())
    law = make_strategy(NAME, 1.0, {}, (1.0,))
    assert law.steered_point == "last_trailer_axle" and law.uses_trailers


def test_the_goal_frame_is_the_goal_pose():
    """Parking at a turned, shifted goal is parking at the origin in the goal's frame."""
    goal = Goal(2.0, -1.0, 0.7)
    c, s = math.cos(goal.theta), math.sin(goal.theta)
    local = (1.0, 1.0, 0.0, 0.0, 0.0)
    world = (goal.x + c * local[0] - s * local[1], goal.y + s * local[0] + c * local[1], 0.7, 0.0, 0.7)
    a = make_strategy(NAME, 1.0, {}, (1.0,))
    b = make_strategy(NAME, 1.0, {}, (1.0,))
    for t in (0.0, 1.0, 2.5):
        oa, ob = a.command(t, local, Goal()), b.command(t, world, goal)
        assert oa.drive_velocity == pytest.approx(ob.drive_velocity, abs=1e-12)
        assert oa.steering_rate == pytest.approx(ob.steering_rate, abs=1e-12)


def test_two_trailers_park_too():
    """n = 6 (the recursion (84) for six states, G = kappa |X2|^(1/8)): from the same sideways start
    with lambda_2..6 = 8 the last axle ends within 5 cm and 0.05 rad (4 mm measured)."""
    lengths = (1.0, 1.0)
    law = make_strategy(NAME, 1.0, {"lambdas": [8.0] * 5}, lengths)
    run = trailer_closed_loop(law, 1.0, lengths, (2.0, 1.0, 0.0, 0.0, 0.0, 0.0), Goal(), 60.0, 0.01)
    poses = run.last_axle_poses(lengths)
    position, heading = np.hypot(poses[:, 0], poses[:, 1]), np.abs(poses[:, 2])
    print(f"\ntwo trailers, last axle from (0, 1): final {position[-1]:.1e} m, {heading[-1]:.1e} rad; within 5 cm "
          f"and 0.05 rad from t = {first_time_within(run.t, np.maximum(position, heading) / 0.05, 1.0):.1f} s; "
          f"peak |v1| {np.abs(run.v1).max():.2f} m/s, |v2| {np.abs(run.v2).max():.2f} rad/s, "
          f"max |beta| {run.max_hitch(lengths):.3f} rad; guards {run.guard_counts()}")
    assert position[-1] < 0.05 and heading[-1] < 0.05
    assert run.max_hitch(lengths) < law.gains.hitch_limit and run.guard_counts() == {}
