"""Fuzzing every registered strategy's :meth:`Strategy.safe_command` (issue 9, item 9).

Over random states (within and beyond the bounds: huge, infinite, NaN), times and references of
the strategy's kind, the command is always finite and within the bounds; after a refused state,
the next command equals the one a fresh strategy gives (a refused state never poisons a law).
"""
from __future__ import annotations

import math
from functools import lru_cache

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from car_common.bounds import DEFAULT_BOUNDS, Bounds, state_problem
from car_control.reference.kinds import build_reference
from car_control.strategies import BUILTIN_STRATEGIES, make_strategy, strategy_class

WHEELBASE = 0.5
#: Laws of a car towing trailers (uses_trailers) get one trailer of this length (m) and states with
#: its heading: the car's heading minus a hitch angle drawn with the state.
TRAILERS = (0.3,)
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: One reference per kind, built as the headless runner builds them.
REFERENCES = {
    "trajectory": [("eight", {"size": 1.0, "angular_frequency": 0.5}), ("line", {"speed": 1.0})],
    "path": [("circle", {"radius": 2.0}), ("sinusoid", {})],
    "goal": [("", {})],
}


@lru_cache(maxsize=None)
def reference(kind: str, index: int):
    curve, params = REFERENCES[kind][index % len(REFERENCES[kind])]
    return build_reference(kind, curve, params, 0.0, "forward", (0.5, -0.3, 0.2), wheelbase=WHEELBASE,
                           sample_period=0.01, duration=20.0)


def law(name: str):
    """A fresh strategy ``name`` (with :data:`TRAILERS` if it controls a car towing trailers)."""
    return make_strategy(name, WHEELBASE, trailers=TRAILERS if strategy_class(name).uses_trailers else ())


def full_state(name: str, state: tuple, hitch: float) -> tuple:
    """``state`` with the trailer heading ``theta - hitch`` for a trailer law."""
    return (*state, state[2] - hitch) if strategy_class(name).uses_trailers else state


def reference_of(name: str, index: int):
    """Reference ``index`` of the strategy's kind, among the curves it accepts (``accepted_curves``)."""
    kind = kind_of(name)
    accepted = strategy_class(name).accepted_curves
    options = [i for i, (curve, _) in enumerate(REFERENCES[kind]) if not accepted or not curve or curve in accepted]
    return reference(kind, options[index % len(options)])


def kind_of(name: str) -> str:
    kind = law(name).reference_kind
    return getattr(kind, "value", kind)


# A sane coordinate, one beyond the bounds, or not a number at all.
sane_xy = st.floats(-5.0, 5.0)
any_xy = st.one_of(sane_xy, st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([1e300, -1e300, 1000.0001, -1e4]))
sane_phi = st.floats(-1.4, 1.4)
any_phi = st.one_of(sane_phi, st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1.5708, -1.571, 3.0]))
angle = st.one_of(st.floats(-7.0, 7.0), st.floats(allow_nan=True, allow_infinity=True))
sane_state = st.tuples(sane_xy, sane_xy, st.floats(-7.0, 7.0), sane_phi)
any_state = st.tuples(any_xy, any_xy, angle, any_phi)
hitch = st.one_of(st.floats(-1.4, 1.4), st.sampled_from([1.5707, -3.0]))
steps = st.lists(st.tuples(st.floats(1e-4, 0.5), st.one_of(sane_state, sane_state, any_state), hitch),
                 min_size=1, max_size=25)


def within(out, bounds: Bounds) -> bool:
    v1, v2 = out.drive_velocity, out.steering_rate
    return (math.isfinite(v1) and math.isfinite(v2) and abs(v1) <= bounds.max_speed
            and abs(v2) <= bounds.max_steering_rate)


@pytest.mark.parametrize("name", BUILTIN_STRATEGIES)
@SETTINGS
@given(t0=st.floats(0.0, 30.0), ref=st.integers(0, 1), run=steps)
def test_every_command_is_finite_and_within_the_bounds(name, t0, ref, run):
    strategy = law(name)
    r = reference_of(name, ref)
    t = t0
    refused_before = False
    for dt, state, beta in run:
        t += dt
        state = full_state(name, state, beta)
        out = strategy.safe_command(t, state, r)
        assert within(out, DEFAULT_BOUNDS), (name, t, state, out)
        problem = state_problem(DEFAULT_BOUNDS, *state[:4])
        assert out.refused == problem
        if problem:
            assert (out.drive_velocity, out.steering_rate) == (0.0, 0.0)
        elif refused_before:
            fresh = law(name).safe_command(t, state, r)
            assert (out.drive_velocity, out.steering_rate) == (fresh.drive_velocity, fresh.steering_rate), \
                (name, t, state)
        refused_before = bool(problem)


@pytest.mark.parametrize("name", BUILTIN_STRATEGIES)
@SETTINGS
@given(t=st.floats(0.0, 30.0), state=sane_state, beta=st.floats(-1.4, 1.4), bounds=st.builds(
    Bounds, max_speed=st.floats(0.01, 1e3), max_steering_rate=st.floats(0.01, 1e4),
    max_steering_angle=st.floats(1.41, 1.5707), workspace=st.floats(6.0, 1e7)))
def test_tighter_bounds_are_respected_too(name, t, state, beta, bounds):
    out = law(name).safe_command(t, full_state(name, state, beta), reference_of(name, 0), bounds)
    assert within(out, bounds) and out.refused == ""
