"""Fuzzing the laws of a car towing trailers over long runs of jumping states (review of issue 14).

Two trailers, sequences of up to 150 calls with states that jump anywhere (hitch angles up to and
beyond pi/2, steering near its bound) and times that go forward, backward or stand still: no call
raises, every command is finite and within the bounds, and the law still answers a sane state like
a fresh one does once it has been given one (no poisoned compensator).
"""
from __future__ import annotations

import math
from functools import lru_cache

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from car_common.bounds import DEFAULT_BOUNDS
from car_control.reference.kinds import build_reference
from car_control.strategies import BUILTIN_STRATEGIES, make_strategy, strategy_class

WHEELBASE = 0.5
TRAILERS = (0.3, 0.2)
TRAILER_LAWS = [n for n in BUILTIN_STRATEGIES if strategy_class(n).uses_trailers]
#: Gains for two trailers where the defaults are sized for one (the parking law's lambdas: one per
#: chained coordinate x2..xn, n = N + 4; a wrong count is refused, tested with the law).
GAINS = {"trailer_time_varying_parking": {"lambdas": [8.0] * 5}}
SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@lru_cache(maxsize=None)
def reference(name: str):
    kind = str(getattr(strategy_class(name)._reference_kind, "value", strategy_class(name)._reference_kind))
    curve, params = {"trajectory": ("eight", {"size": 1.0, "angular_frequency": 0.5}),
                     "path": ("circle", {"radius": 2.0}), "goal": ("", {})}[kind]
    return build_reference(kind, curve, params, 0.0, "forward", (0.5, -0.3, 0.2), wheelbase=WHEELBASE,
                           sample_period=0.01, duration=20.0)


hitch = st.one_of(st.floats(-1.4, 1.4), st.sampled_from([1.5707, -1.5709, 3.0, 1.2, -1.2]))
car = st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(-7.0, 7.0), st.floats(-1.45, 1.45))
step = st.tuples(st.floats(-0.3, 0.5), car, hitch, hitch)


def full(state: tuple, b1: float, b2: float) -> tuple:
    return (*state, state[2] - b1, state[2] - b1 - b2)


@pytest.mark.parametrize("name", TRAILER_LAWS)
@SETTINGS
@given(run=st.lists(step, min_size=20, max_size=150))
def test_long_jumping_runs_never_raise_and_stay_within_the_bounds(name, run):
    law = make_strategy(name, WHEELBASE, GAINS.get(name), trailers=TRAILERS)
    r = reference(name)
    t = 0.0
    for dt, state, b1, b2 in run:
        t = max(0.0, t + dt)
        out = law.safe_command(t, full(state, b1, b2), r)
        v1, v2 = out.drive_velocity, out.steering_rate
        assert math.isfinite(v1) and math.isfinite(v2), (name, t, state, out)
        assert abs(v1) <= DEFAULT_BOUNDS.max_speed and abs(v2) <= DEFAULT_BOUNDS.max_steering_rate
    # afterwards, a sane state in line is answered as a fresh law answers it after a reset
    sane = (0.2, -0.1, 0.3, 0.05, 0.3, 0.3)
    law.reset()
    fresh = make_strategy(name, WHEELBASE, GAINS.get(name), trailers=TRAILERS)
    a, b = law.safe_command(t + 0.01, sane, r), fresh.safe_command(t + 0.01, sane, r)
    assert (a.drive_velocity, a.steering_rate) == (b.drive_velocity, b.steering_rate)
