"""The reference builder: one data path from a scenario's reference description to what strategies consume."""
from __future__ import annotations

import math
import subprocess
import sys

import pytest

from car_control.reference.builder import path_points
from car_control.reference.kinds import build_reference, build_reference_from_spec
from car_control.reference.types import Goal

pytest.importorskip("car_control.curves")
pytest.importorskip("car_control.reference.flat_output")
pytest.importorskip("car_control.reference.path")

from car_control.curves import make_curve  # noqa: E402
from car_control.reference.curve_trajectory import CurveTrajectory  # noqa: E402
from car_control.reference.path import PathSequence, SampledPath  # noqa: E402
from car_control.reference.trajectory import SampledTrajectory  # noqa: E402

CIRCLE = {"radius": 2.0, "angular_velocity": 0.5}


def test_goal():
    g = build_reference("goal", goal=(1.0, -2.0, 0.5), wheelbase=1.0, sample_period=0.001, duration=5.0)
    assert g == Goal(1.0, -2.0, 0.5)
    with pytest.raises(ValueError, match="reference.goal"):
        build_reference("goal", goal=(1.0, float("nan"), 0.0), wheelbase=1.0, sample_period=0.001, duration=5.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"kind": "wander"}, "reference.kind"),
    ({"kind": "trajectory"}, "reference.curve"),
    ({"kind": "goal", "direction": "sideways"}, "reference.direction"),
    ({"kind": "goal", "wheelbase": 0.0}, "wheelbase"),
    ({"kind": "goal", "duration": -1.0}, "duration"),
    ({"kind": "goal", "sample_period": 0.0}, "sample_period"),
])
def test_bad_arguments_are_refused(kwargs, match):
    args = {"wheelbase": 1.0, "sample_period": 0.001, "duration": 1.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        build_reference(**args)


def test_trajectory_covers_the_run_in_absolute_time():
    ref = build_reference("trajectory", "circle", CIRCLE, start_time=1.0, wheelbase=1.0,
                          sample_period=0.01, duration=6.0)
    assert isinstance(ref, (CurveTrajectory, SampledTrajectory))
    curve = make_curve("circle", CIRCLE, "forward")
    for t in (1.0, 2.5, 6.0):  # sim time t is curve time t - 1
        s, c = ref.sample(t), curve.sample(t - 1.0)
        assert (s.x, s.y) == pytest.approx((c.x, c.y), abs=1e-12)
        assert (s.dx, s.dy) == pytest.approx((c.dx, c.dy), abs=1e-12)
    assert ref.start_time == pytest.approx(1.0)
    assert ref.start_time + ref.duration == pytest.approx(6.0)
    assert len(ref) == 501


def test_backward_trajectory_carries_the_direction():
    ref = build_reference("trajectory", "line", {"speed": 1.0}, direction="backward", wheelbase=1.0,
                          sample_period=0.01, duration=2.0)
    assert ref.sample(1.0).direction == -1


def test_closed_curves_make_closed_paths_of_one_lap():
    path = build_reference("path", "circle", CIRCLE, wheelbase=1.0, sample_period=0.001, duration=60.0)
    assert isinstance(path, SampledPath) and path.closed
    assert path.length == pytest.approx(2 * math.pi * 2.0, rel=1e-4)
    s, d, *_ = path.project(0.0, 2.0 - 2.5)  # 0.5 m outside the circle below its start
    assert d == pytest.approx(-0.5, abs=1e-4)
    eight = build_reference("path", "eight", {}, wheelbase=1.0, sample_period=0.001, duration=60.0)
    assert isinstance(eight, SampledPath) and eight.closed


def test_open_curves_make_open_paths_over_the_run():
    path = build_reference("path", "line", {"speed": 0.5}, wheelbase=1.0, sample_period=0.001, duration=8.0)
    assert not path.closed
    assert path.length == pytest.approx(4.0, rel=1e-6)
    cusp = build_reference("path", "cusp", {}, wheelbase=1.0, sample_period=0.001, duration=10.0)
    assert isinstance(cusp, PathSequence) and len(cusp.segments) == 2


def test_path_points_stop_at_the_curve_duration():
    curve = make_curve("cusp", {"cusp_time": 2.0}, "forward")
    xs, ys = path_points(curve, 100.0)
    assert len(xs) == 401  # 2 T = 4 s at 0.01 s


def test_from_spec_matches_plain_arguments():
    from car_tools.scenario import ReferenceSpec
    spec = ReferenceSpec(kind="trajectory", curve="sinusoid", params={"amplitude": 0.5}, start_time=0.0)
    a = build_reference_from_spec(spec, 1.0, 0.01, 3.0)
    b = build_reference("trajectory", "sinusoid", {"amplitude": 0.5}, wheelbase=1.0, sample_period=0.01, duration=3.0)
    for t in (0.0, 1.234, 3.0):
        assert a.sample(t) == b.sample(t)


def test_car_control_does_not_import_car_tools():
    code = ("import sys, car_control.reference.kinds as rb; "
            "rb.build_reference('trajectory', 'circle', {}, wheelbase=1.0, sample_period=0.1, duration=1.0); "
            "rb.build_reference('path', 'circle', {}, wheelbase=1.0, sample_period=0.1, duration=10.0); "
            "bad = [m for m in sys.modules if m.startswith('car_tools')]; assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_path_from_points_rebuilds_the_same_path():
    from car_control.reference.builder import path_from_points
    curve = make_curve("eight", {}, "forward")
    built = build_reference("path", "eight", {}, wheelbase=1.0, sample_period=0.001, duration=30.0)
    again = path_from_points(*path_points(curve, 30.0))
    assert again.s == built.s and again.c == built.c and again.closed == built.closed
    with pytest.raises(ValueError, match="at least 3"):
        path_from_points([0.0, 1.0], [0.0, 0.0])


def test_a_ten_minute_trajectory_costs_no_more_than_a_short_one():
    """Finding 7 ("the reference grows with the run"): the trajectory of a 600 s run at 1 kHz
    (600k samples) is built without evaluating its table, and sampling the whole run holds a
    bounded number of nodes (chunks), the same as for a 10 s run."""
    held = {}
    for duration in (10.0, 600.0):
        ref = build_reference("trajectory", "sinusoid", {}, wheelbase=1.0, sample_period=0.001, duration=duration)
        assert len(ref) == int(round(duration / 0.001)) + 1
        assert ref.nodes_held == 0                        # nothing evaluated at construction
        peak = 0
        for k in range(0, len(ref), 97):
            ref.sample(k * 0.001)
            peak = max(peak, ref.nodes_held)
        held[duration] = peak
    assert held[600.0] == held[10.0] <= 4 * (2048 + 2)
