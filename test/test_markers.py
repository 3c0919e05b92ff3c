"""The drawing geometry of the visualizer (car_common.markers, car_control.reference.display), without ROS."""
from __future__ import annotations

import math

import pytest

from car_common.markers import (
    ARROW,
    CUBE,
    LINE_STRIP,
    CarGeometry,
    DrivenPath,
    FrameClock,
    car_shapes,
    decimate_indices,
    goal_shape,
    point_shape,
    polyline_shape,
)
from car_control.reference.display import trajectory_point, trajectory_polyline
from car_control.reference.kinds import ReferenceKind, build_reference


def test_car_body_and_wheels_sit_where_the_figures_draw_them():
    g = CarGeometry.of_wheelbase(2.0)
    theta, phi = 0.5, 0.3
    shapes = car_shapes(1.0, -1.0, theta, phi, g)
    assert [s.id for s in shapes] == [0, 1, 2, 3, 4] and {s.kind for s in shapes} == {CUBE}
    body, rear_left, rear_right, front_left, front_right = shapes
    # the body is centred half a wheelbase ahead of the rear axle, l + 2 overhang long, 0.5 l wide
    assert (body.x, body.y) == pytest.approx((1.0 + math.cos(theta), -1.0 + math.sin(theta)))
    assert body.scale[:2] == pytest.approx((2.0 + 2 * 0.4, 1.0)) and body.yaw == theta
    # rear wheels on the rear axle, half the width to each side, along the heading
    assert (rear_left.x, rear_left.y) == pytest.approx((1.0 - 0.5 * math.sin(theta), -1.0 + 0.5 * math.cos(theta)))
    assert (rear_right.x, rear_right.y) == pytest.approx((1.0 + 0.5 * math.sin(theta), -1.0 - 0.5 * math.cos(theta)))
    assert rear_left.yaw == rear_right.yaw == theta
    # front wheels a wheelbase ahead, turned by phi
    for wheel, side in ((front_left, 1.0), (front_right, -1.0)):
        assert (wheel.x, wheel.y) == pytest.approx((1.0 + 2 * math.cos(theta) - side * 0.5 * math.sin(theta),
                                                    -1.0 + 2 * math.sin(theta) + side * 0.5 * math.cos(theta)))
        assert wheel.yaw == pytest.approx(theta + phi)
        assert wheel.scale[0] == pytest.approx(0.25 * 2.0)
    assert front_left.color != rear_left.color  # the steered wheels stand out, as in the figures
    for s in shapes:
        assert all(math.isfinite(v) for v in (s.x, s.y, s.z, s.yaw, *s.scale, *s.color))
        assert s.z > 0  # standing on the ground plane


@pytest.mark.parametrize("wheelbase", [0.0, -1.0, math.nan, math.inf])
def test_a_car_without_a_positive_finite_wheelbase_is_refused(wheelbase):
    with pytest.raises(ValueError, match="wheelbase"):
        CarGeometry.of_wheelbase(wheelbase)


def test_decimation_keeps_the_ends_and_the_bound():
    assert decimate_indices(0, 10) == []
    assert decimate_indices(5, 10) == [0, 1, 2, 3, 4]
    idx = decimate_indices(100_001, 1000)
    assert idx[0] == 0 and idx[-1] == 100_000 and len(idx) <= 1000 and idx == sorted(set(idx))


def test_polyline_skips_non_finite_points_and_needs_two():
    shape = polyline_shape([0.0, math.nan, 1.0, 2.0], [0.0, 1.0, math.inf, 2.0], width=0.01)
    assert shape.kind == LINE_STRIP and shape.points == ((0.0, 0.0, 0.0), (2.0, 2.0, 0.0))
    assert shape.scale[0] == 0.01
    assert polyline_shape([0.0, math.nan], [0.0, 0.0], width=0.01) is None
    assert len(polyline_shape(list(range(5000)), [0.0] * 5000, 0.01, max_points=300).points) <= 300


def test_goal_and_point_are_refused_when_not_finite():
    arrow = goal_shape(1.0, 2.0, 0.5, length=0.1)
    assert arrow.kind == ARROW and (arrow.x, arrow.y, arrow.yaw) == (1.0, 2.0, 0.5) and arrow.scale[0] == 0.1
    assert goal_shape(math.nan, 0.0, 0.0, 0.1) is None
    assert point_shape(0.0, math.inf, 0.1) is None
    assert point_shape(1.0, 1.0, 0.1).scale == (0.1, 0.1, 0.1)


def test_driven_path_is_decimated_by_distance_and_bounded():
    path = DrivenPath(spacing=0.0499, max_poses=100)
    kept = [path.add(k * 1_000_000, 0.001 * k, 0.0, 0.0) for k in range(1001)]  # 1 m in 1 mm steps
    assert kept[0] and sum(kept) == 21  # every 50 mm
    assert path.drawn()[-1].x == pytest.approx(1.0)   # the path ends at the car
    assert all(p.stamp_ns == round(p.x * 1e9) for p in path.poses)
    for k in range(1001, 20_001):
        path.add(k * 1_000_000, 0.001 * k, 0.0, 0.0)
    assert len(path.poses) <= 100 and path.poses[0].x == 0.0 and path.poses[-1].x == pytest.approx(20.0)
    stamps = [p.stamp_ns for p in path.poses]
    assert stamps == sorted(stamps)
    assert not path.add(30_000_000_000, math.nan, 0.0, 0.0)
    assert all(math.isfinite(p.x) for p in path.drawn())


def test_driven_path_keeps_turns_in_place_and_restarts_on_a_new_run():
    path = DrivenPath(spacing=0.05, max_poses=100)
    path.add(0, 0.0, 0.0, 0.0)
    assert path.add(1, 0.0, 0.0, 0.2)          # turned 0.2 rad without moving
    assert not path.add(2, 0.01, 0.0, 0.2)
    path.add(0, 5.0, 5.0, 0.0)                 # stamp went back: a new run
    assert [(p.x, p.y) for p in path.poses] == [(5.0, 5.0)]


def test_frame_clock_draws_one_state_per_period_of_sim_time():
    clock = FrameClock(50_000_000)   # 20 Hz
    drawn = [k for k in range(0, 3001) if clock.due(k * 1_000_000)]   # 3 s at 1 kHz
    assert drawn == list(range(0, 3001, 50))
    clock = FrameClock(50_000_000)
    drawn = [k for k in range(0, 300, 7) if clock.due(k * 1_000_000)]  # states not on the grid
    assert drawn == [0, 56, 105, 154, 203, 252]
    assert clock.due(0)      # a new run starts over at once


def test_trajectory_polyline_and_point_follow_the_reference():
    traj = build_reference(ReferenceKind.TRAJECTORY, "eight", {"size": 1.0, "angular_frequency": 0.5}, 0.0,
                           "forward", wheelbase=0.1, sample_period=0.001, duration=12.5)
    xs, ys = trajectory_polyline(traj, max_points=200)
    assert len(xs) == len(ys) == 200
    table = traj.window(0, len(traj)).columns()
    # the polyline's points lie on the table: its first and last nodes, and every point near a node
    assert (xs[0], ys[0]) == pytest.approx((table["x"][0], table["y"][0]))
    assert (xs[-1], ys[-1]) == pytest.approx((table["x"][-1], table["y"][-1]))
    for t in (0.0, 3.3, 12.5, 20.0):
        sample = traj.sample(t)
        assert trajectory_point(traj, t) == pytest.approx((sample.x, sample.y), abs=1e-9)
    head = traj.window(0, 2000)   # an eager table (the head alone)
    hx, hy = trajectory_polyline(head, max_points=100)
    assert len(hx) <= 101 and hx[-1] == head.x[-1]
    assert trajectory_point(head, 1.0) == pytest.approx((head.sample(1.0).x, head.sample(1.0).y))
