"""Input-scaling path following (58)-(59) on the path chained form (15)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from car_control.reference.kinds import ReferenceKind
from car_control.reference.path import PathSequence, SampledPath
from car_control.strategies import make_strategy
from closed_loop_helpers import closed_loop

NAME = "input_scaling_path_following"
PERIOD = 0.005  # s


def circle_path(radius=5.0):
    a = np.linspace(0, 2 * math.pi, int(2 * math.pi * radius / 0.05) + 1)
    return SampledPath.from_points(radius * np.cos(a), radius * np.sin(a))


def test_declares_path_reference_and_chapter_consistent_gains():
    s = make_strategy(NAME, 1.0)
    assert s.reference_kind == ReferenceKind.PATH
    assert (s.gains.k1, s.gains.k2, s.gains.k3) == (1.0, 3.0, 3.0)  # (s + 1)^3
    with pytest.raises(ValueError, match="k1"):
        make_strategy(NAME, 1.0, {"k1": 0.0})


@pytest.mark.parametrize("speed", [1.0, -1.0])
@pytest.mark.parametrize("offset, heading", [(0.5, 0.3), (-0.8, -0.2)])
def test_converges_to_a_circle_from_offsets(speed, offset, heading):
    path = circle_path()
    start = (5.0 + offset, 0.0, math.pi / 2 + heading, 0.0)
    log = closed_loop(make_strategy(NAME, 1.0, {"path_speed": speed}), 1.0, start, path, 25.0, PERIOD)
    d0 = abs(log[0][2].diagnostics["d"])
    final = log[-1][2].diagnostics
    assert d0 == pytest.approx(abs(offset), abs=1e-6)
    assert abs(final["d"]) < 1e-4 and abs(final["theta_p"]) < 1e-3
    assert math.copysign(1, log[-1][2].drive_velocity) == math.copysign(1, speed)
    assert all(not out.guard for _, _, out in log)


def test_converges_to_a_sinusoid():
    xs = np.linspace(0, 12, 241)
    path = SampledPath.from_points(xs, np.sin(xs))
    log = closed_loop(make_strategy(NAME, 1.0), 1.0, (0.0, 0.5, 0.0, 0.0), path, 14.0, PERIOD)
    tail = [abs(out.diagnostics["d"]) for t, _, out in log if t > 10.0]
    assert max(tail) < 5e-3


def test_follows_a_path_with_a_cusp_reversing_after_it():
    xs = np.concatenate([np.linspace(0, 6, 61), np.linspace(6, 0, 61)[1:]])
    ys = np.concatenate([np.zeros(61), 0.05 * np.linspace(0, 6, 61)[1:] ** 2])
    path = PathSequence.from_points(xs, ys)
    log = closed_loop(make_strategy(NAME, 1.0), 1.0, (0.0, 0.3, 0.0, 0.0), path, 12.5, PERIOD)
    before = [out for t, _, out in log if t < 5.9]
    after = [out for t, _, out in log if t > 7.0]
    assert all(o.drive_velocity > 0 and o.diagnostics["segment"] == 0 for o in before)
    assert all(o.drive_velocity < 0 and o.diagnostics["segment"] == 1 for o in after)
    assert max(abs(o.diagnostics["d"]) for o in after) < 0.02


@settings(max_examples=150, deadline=None)
@given(x=st.floats(-10, 10), y=st.floats(-10, 10), theta=st.floats(-4, 4), phi=st.floats(-1.5, 1.5),
       speed=st.floats(-3, 3))
def test_commands_always_finite(x, y, theta, phi, speed):
    path = _PATH
    s = make_strategy(NAME, 1.0, {"path_speed": speed})
    out = s.command(0.0, (x, y, theta, phi), path)
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)


_PATH = circle_path(3.0)
