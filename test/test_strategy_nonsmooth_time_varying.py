"""Nonsmooth time-varying feedback, Sect. 4.2: recursion (84), law (86), sampled gain (88)."""
from __future__ import annotations

import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from car_control.reference.kinds import ReferenceKind
from car_control.reference.types import Goal
from car_control.strategies import make_strategy
from car_control.strategies.nonsmooth_time_varying import BacksteppingLaw, sampled_gain
from car_tools.scenario import load_scenario
from closed_loop_helpers import closed_loop

NAME = "nonsmooth_time_varying"
TWO_PI = 2 * math.pi


def scenario_loop(name, period, duration):
    """The closed loop of scenario ``name`` towards the origin, for ``duration`` s in steps of ``period`` s."""
    sc = load_scenario(name)
    s = make_strategy(sc.strategy.name, sc.vehicle.wheelbase, sc.strategy.gains)
    return closed_loop(s, 1.0, sc.initial_state, Goal(), duration, period)


def test_defaults_are_the_chapter_values():
    s = make_strategy(NAME, 1.0)
    g = s.gains
    assert (g.K, g.omega, g.kappa, g.lambdas) == (2.0, 1.0, 3.0, (1.0, 1.0, 1.0))
    assert s.reference_kind == ReferenceKind.GOAL
    assert s.period == pytest.approx(TWO_PI) and s.beta == pytest.approx(1 / math.pi)
    with pytest.raises(ValueError, match="lambdas"):
        make_strategy(NAME, 1.0, {"lambdas": [1.0, 0.0, 1.0]})


def test_recursion_matches_the_n4_closed_forms():
    lam2, lam3, lam4 = 0.7, 1.3, 2.1
    law = BacksteppingLaw(4, (lam2, lam3, lam4), 1.0)
    rng = random.Random(1)
    for _ in range(20):
        fv = [rng.uniform(-2, 2) for _ in range(law.order)]
        f, fd, fdd = fv[0], fv[1], fv[2]
        assert law.g_value(3, 4, fv) == pytest.approx(-lam4)
        assert law.g_value(2, 3, fv) == pytest.approx(-lam3 - lam4 * f ** 2)
        assert law.g_value(2, 4, fv) == pytest.approx(-lam4 * (lam3 * f ** 4 + 4 * fd))
        assert law.gdot_value(2, 3, fv) == pytest.approx(-2 * lam4 * f * fd)
        assert law.gdot_value(2, 4, fv) == pytest.approx(-4 * lam3 * lam4 * f ** 3 * fd - 4 * lam4 * fdd)
        assert law.g_value(2, 5, fv) == 0.0
    # x2^d with the f-dot term the text lost
    k, t, x = 1.3, 0.8, (0.0, 0.4, -0.3, 0.7)
    f, fd = law.f_derivatives(t)[:2]
    x2d = -(lam3 * f ** 2 + lam4 * f ** 4) * x[2] / k - (lam3 * lam4 * f ** 6 + 4 * lam4 * f ** 2 * fd) * x[3] / k ** 2
    assert law.references(k, t, x)[0] == pytest.approx(x2d)
    assert law.references(k, t, x)[1] == pytest.approx(-lam4 * f ** 4 * x[3] / k)


def test_f_derivatives():
    law = BacksteppingLaw(5, (1, 1, 1, 1), 1.7)
    t, h = 0.9, 1e-5
    fv = law.f_derivatives(t)
    for m in range(law.order - 1):
        numeric = (law.f_derivatives(t + h)[m] - law.f_derivatives(t - h)[m]) / (2 * h)
        assert fv[m + 1] == pytest.approx(numeric, rel=1e-6, abs=1e-8)


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_backstepping_references_satisfy_82_and_u2_is_81(n):
    """k f x_{j-1}^d = -lambda_j f^(2j-3) (x_j - x_j^d) + d/dt x_j^d, and Gamma X2 = (81)."""
    rng = random.Random(n)
    lambdas = [rng.uniform(0.5, 2.0) for _ in range(n - 1)]
    law = BacksteppingLaw(n, lambdas, 1.0)
    k, t = 0.8, 1.1
    x = [0.0] + [rng.uniform(-1, 1) for _ in range(n - 1)]
    u2_probe = 0.37

    def rates(tt, xx):  # x1' = k f, x2' = u2, x_j' = k f x_{j-1}
        f = law.f_derivatives(tt)[0]
        return [k * f, u2_probe] + [k * f * xx[j - 2] for j in range(3, n + 1)]

    h = 1e-5
    r = rates(t, x)
    xp = [a + h * b for a, b in zip(x, r)]
    xm = [a - h * b for a, b in zip(x, r)]
    ref, refp, refm = law.references(k, t, x), law.references(k, t + h, xp), law.references(k, t - h, xm)
    ref_dot = [(p - m) / (2 * h) for p, m in zip(refp, refm)]
    f = law.f_derivatives(t)[0]
    for j in range(3, n + 1):  # ref index i-2 <-> x_i^d
        lhs = k * f * ref[j - 3]
        rhs = -lambdas[j - 2] * f ** (2 * j - 3) * (x[j - 1] - ref[j - 2]) + ref_dot[j - 2]
        assert lhs == pytest.approx(rhs, rel=1e-6, abs=1e-9)
    # (81) with the x2-dependence of x2^d: x2^d does not depend on x2, so d/dt x2^d is independent of u2
    u2_81 = -lambdas[0] * (x[1] - ref[0]) + ref_dot[0]
    u2_86 = sum(g * xj for g, xj in zip(law.gammas(k, t), x[1:]))
    assert u2_86 == pytest.approx(u2_81, rel=1e-6, abs=1e-9)


def test_sampled_gain_88():
    beta = 1 / math.pi
    assert sampled_gain((0.0, 0.0, 0.0, 0.0), beta, 3.0, 2.0) == 0.0
    g = 3.0 * math.sqrt(0.01 + 0.04 + 0.09) ** 0.25
    assert sampled_gain((0.0, 0.1, 0.2, 0.3), beta, 3.0, 2.0) == pytest.approx(-beta * g)  # sgn(0) = 1
    assert sampled_gain((-0.5, 0.1, 0.2, 0.3), beta, 3.0, 2.0) == pytest.approx(-beta * (-0.5 - g))
    assert sampled_gain((100.0, 0.0, 0.0, 0.0), beta, 3.0, 2.0) == -2.0  # saturated


def sign_changes(log):
    times, prev = [], 0.0
    for t, _, out in log:
        u = out.diagnostics["u1"]
        if u != 0.0 and prev != 0.0 and (u > 0) != (prev > 0):
            times.append(t)
        if u != 0.0:
            prev = u
    return times


def envelope(log, q_index, h):
    """max |q| over the h-th period [h T, (h+1) T)."""
    return max(abs(state[q_index]) for t, state, _ in log if h * TWO_PI <= t < (h + 1) * TWO_PI)


@pytest.mark.parametrize("scenario", ["fig34_nonsmooth_tv_I", "fig41_nonsmooth_tv_II"])
def test_u1_switches_only_at_multiples_of_T_and_X2_decays_faster_than_x(scenario):
    period = 0.002
    log = scenario_loop(scenario, period, 8 * TWO_PI)
    changes = sign_changes(log)
    print(f"{scenario}: u1 sign changes at {[round(t, 3) for t in changes]} s")
    assert changes
    for t in changes:
        offset = t - TWO_PI * round(t / TWO_PI)
        assert 0.0 <= offset < period + 1e-12
    # continuity of u1 at the switches (f(hT) = 0)
    for t, _, out in log:
        if any(abs(t - c) < 1e-9 for c in changes):
            assert abs(out.diagnostics["u1"]) < 1e-5
    rates = {}
    for name, idx in (("x", 0), ("y", 1), ("theta", 2), ("phi", 3)):
        rates[name] = (envelope(log, idx, 7) / envelope(log, idx, 2)) ** (1 / 5)
    print(f"{scenario}: per-period decay factor of the envelopes (periods 2->7): "
          + ", ".join(f"{k} {v:.3f}" for k, v in rates.items()))
    for name in ("y", "theta", "phi"):
        assert rates[name] < 0.8 * rates["x"]
    assert rates["x"] < 1.0
    final = log[-1][1]
    assert max(abs(final[1]), abs(final[2])) < 1e-3


def test_sampling_restarts_after_reset_and_time_going_back():
    s = make_strategy(NAME, 1.0)
    s.command(0.0, (-1.0, -1.0, -0.5, 0.0), Goal())
    k0 = s.command(1.0, (3.0, -1.0, -0.5, 0.0), Goal()).diagnostics["k"]
    assert k0 == s.command(0.0, (-1.0, -1.0, -0.5, 0.0), Goal()).diagnostics["k"]  # held within [0, T)
    k1 = s.command(TWO_PI - 1e-12, (3.0, -1.0, -0.5, 0.0), Goal()).diagnostics["k"]  # t = T up to rounding
    assert k1 != k0
    s.reset()
    assert s.command(0.5, (3.0, -1.0, -0.5, 0.0), Goal()).diagnostics["k"] == k1


def test_zero_gain_and_singularity_are_guarded():
    s = make_strategy(NAME, 1.0)
    out = s.command(0.0, (0.0, 0.0, 0.0, 0.0), Goal())
    assert "k_zero" in out.guard and out.drive_velocity == 0.0 and out.steering_rate == 0.0
    out = make_strategy(NAME, 1.0).command(1.0, (1.0, 1.0, -math.pi / 2, 0.1), Goal())
    assert "chained_singularity" in out.guard
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)


@settings(max_examples=150, deadline=None)
@given(state=st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-7, 7), st.floats(-1.55, 1.55)),
       goal=st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-4, 4)), t=st.floats(0, 100),
       t0=st.floats(0, 100))
def test_commands_always_finite(state, goal, t, t0):
    s = make_strategy(NAME, 1.0)
    s.command(t0, (0.1, -0.2, 0.05, 0.0), Goal(*goal))  # sample k somewhere else first
    out = s.command(t, state, Goal(*goal))
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)
