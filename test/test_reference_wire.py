"""Round trips of the reference messages (lossless) and refusal of malformed ones (no ROS graph)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

from car_common.ros.codecs import time_to_ns
from car_control.nodes import reference_wire as wire
from car_control.nodes import trajectory_wire as tw
from car_control.reference import spec as ref_spec
from car_control.reference.builder import path_points
from car_control.reference.kinds import build_reference
from car_control.reference.trajectory import SampledTrajectory
from car_control.reference.types import Goal

COLUMNS = ("x", "y", "theta", "dx", "dy", "dtheta", "ddx", "ddy", "ddtheta")


def _wire(msg):
    """The message as a subscriber gets it (serialised and back)."""
    return deserialize_message(serialize_message(msg), type(msg))


def _trajectory(curve="sinusoid", direction="forward", start_time=0.5, duration=3.0, period=0.001):
    return build_reference("trajectory", curve, {}, start_time, direction, wheelbase=1.0,
                           sample_period=period, duration=duration)


@pytest.mark.parametrize("curve,direction", [("sinusoid", "forward"), ("circle", "backward"),
                                             ("eight", "forward"), ("cusp", "backward"), ("line", "backward")])
def test_trajectory_round_trip_is_lossless(curve, direction):
    lazy = _trajectory(curve, direction)
    traj = lazy.window(0, len(lazy))      # the table the lazy reference evaluates, whole
    msg = wire.trajectory_to_msg(lazy)
    assert msg.header.frame_id == "odom" and list(msg.joint_names) == ["base_link"]
    assert time_to_ns(msg.header.stamp) == traj.start_time_ns == 500_000_000
    back, reason = wire.msg_to_trajectory(_wire(msg))
    assert reason == "" and isinstance(back, SampledTrajectory)
    assert np.array_equal(back.times_ns, traj.times_ns) and back.times_ns.dtype == np.int64
    assert back.start_time_ns == traj.start_time_ns
    assert back.direction == traj.direction == (1 if direction == "forward" else -1)
    for name in COLUMNS:
        tol = 1e-15 if name == "theta" else 0.0  # theta travels as a quaternion
        np.testing.assert_allclose(getattr(back, name), getattr(traj, name), rtol=0, atol=tol, err_msg=name)
    # What the controller samples is what the headless run samples.
    for t in np.linspace(0.0, 4.0, 301):
        a, b = lazy.sample(float(t)), back.sample(float(t))
        assert a.direction == b.direction
        for f in ("x", "y", "dx", "dy", "ddx", "ddy", "dddx", "dddy", "theta"):
            assert abs(getattr(a, f) - getattr(b, f)) <= 1e-12, (t, f)


def test_trajectory_fields_are_packed_as_documented():
    traj = SampledTrajectory([0, 1_000_000, 2_500_000], [1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [0.1, 0.2, 0.3],
                             [7.0, 8.0, 9.0], [1.5, 2.5, 3.5], [0.01, 0.02, 0.03], [-1.0, -2.0, -3.0],
                             [-4.0, -5.0, -6.0], [0.5, 0.6, 0.7], start_time_ns=3_000_000_123)
    msg = wire.trajectory_to_msg(traj)
    p = msg.points[2]
    assert (p.time_from_start.sec, p.time_from_start.nanosec) == (0, 2_500_000)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 123)
    tr, v, a = p.transforms[0], p.velocities[0], p.accelerations[0]
    assert (tr.translation.x, tr.translation.y, tr.translation.z) == (3.0, 6.0, 0.0)
    assert math.isclose(2 * math.atan2(tr.rotation.z, tr.rotation.w), 0.3, abs_tol=1e-15)
    assert (v.linear.x, v.linear.y, v.angular.z) == (9.0, 3.5, 0.03)
    assert (a.linear.x, a.linear.y, a.angular.z) == (-3.0, -6.0, 0.7)


def test_direction_rule_first_moving_sample():
    # heading opposite to the velocity at the first moving sample: backward
    theta = np.array([0.0, math.pi, math.pi])
    assert tw.infer_direction(theta, np.array([0.0, 1.0, 1.0]), np.zeros(3)) == -1
    assert tw.infer_direction(np.zeros(3), np.array([0.0, 1.0, -1.0]), np.zeros(3)) == 1
    assert tw.infer_direction(np.zeros(3), np.zeros(3), np.zeros(3)) == 1  # never moves: forward


def _bad_trajectory_msgs():
    base = wire.trajectory_to_msg(_trajectory(duration=0.505, period=0.001))
    empty = MultiDOFJointTrajectory(joint_names=["base_link"])
    yield "empty", empty, "no points"
    m = _wire(base)
    m.points[2].transforms[0].translation.x = float("nan")
    yield "nan", m, "non-finite value at point 2"
    m = _wire(base)
    m.points[3].accelerations[0].angular.z = float("inf")
    yield "inf", m, "non-finite value at point 3"
    m = _wire(base)
    m.points[4].time_from_start = m.points[3].time_from_start
    yield "repeated time", m, "not strictly increasing at point 4"
    m = _wire(base)
    m.points[1].time_from_start.sec = 7
    yield "non-monotonic", m, "not strictly increasing at point 2"
    m = _wire(base)
    m.joint_names = ["wheel"]
    yield "joint name", m, "base_link"
    m = _wire(base)
    m.points[0].velocities = []
    yield "no velocities", m, "point 0 lacks"
    m = _wire(base)
    q = m.points[1].transforms[0].rotation
    q.x = q.y = q.z = q.w = 0.0
    yield "zero quaternion", m, "zero quaternion at point 1"


@pytest.mark.parametrize("label,msg,expected", list(_bad_trajectory_msgs()),
                         ids=lambda v: v if isinstance(v, str) else "")
def test_malformed_trajectory_refused_with_reason(label, msg, expected):
    value, reason = wire.msg_to_trajectory(msg)
    assert value is None
    assert expected in reason, reason


def test_path_round_trip_and_rebuild_match_headless():
    from car_control.curves import make_curve

    headless = build_reference("path", "circle", {"radius": 2.0}, 0.0, "forward", wheelbase=1.0,
                               sample_period=0.001, duration=5.0)
    xs, ys = path_points(make_curve("circle", {"radius": 2.0}, "forward"), 5.0)
    msg = wire.path_to_msg(xs, ys, stamp_ns=1_500_000_000)
    assert msg.header.frame_id == "odom" and len(msg.poses) == len(xs)
    # pose yaw = tangent: the circle starts heading along +x
    q = msg.poses[0].pose.orientation
    assert abs(2 * math.atan2(q.z, q.w)) < 1e-2
    points, reason = wire.msg_to_path_points(_wire(msg))
    assert reason == "" and points == (xs, ys)  # bit-exact
    path, reason = wire.msg_to_path(_wire(msg))
    assert reason == ""
    for name in ("s", "x", "y", "theta", "c", "dc", "ddc"):
        assert getattr(path, name) == getattr(headless, name), name


def test_malformed_path_refused():
    assert wire.msg_to_path(Path())[1].startswith("path has 0 poses")
    msg = wire.path_to_msg([0.0, 1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 0.0])
    msg.poses[2].pose.position.y = float("nan")
    value, reason = wire.msg_to_path(msg)
    assert value is None and "non-finite position at pose 2" in reason
    # a path the fitter refuses (all points the same) is refused with its reason, not raised
    value, reason = wire.msg_to_path(wire.path_to_msg([1.0] * 8, [2.0] * 8))
    assert value is None and reason.startswith("path refused: "), reason


def test_goal_round_trip_and_refusals():
    goal = Goal(1.25, -2.5, 3.0)
    msg = wire.goal_to_msg(goal, stamp_ns=42)
    assert msg.header.frame_id == "odom" and msg.header.stamp.nanosec == 42
    back, reason = wire.msg_to_goal(_wire(msg))
    assert reason == "" and (back.x, back.y) == (1.25, -2.5) and abs(back.theta - 3.0) < 1e-15
    bad = PoseStamped()
    bad.pose.orientation.w = 0.0
    assert wire.msg_to_goal(bad) == (None, "zero quaternion")
    bad = wire.goal_to_msg(goal)
    bad.pose.position.x = float("nan")
    assert wire.msg_to_goal(bad) == (None, "non-finite goal pose")


# --------------------------------------------------------------------------- serialized trajectories
@pytest.mark.parametrize("frame_id", ["odom", "od", "map_0"])   # both alignments of the points
def test_cdr_reader_reads_the_planner_layout_with_numpy_and_equals_the_message_reader(frame_id):
    traj = _trajectory("eight", "backward", duration=2.5)
    data = serialize_message(wire.trajectory_to_msg(traj, frame_id=frame_id))
    assert tw._fast_cdr_columns(data) is not None          # no Python object per point
    fast, reason = tw.trajectory_arrays_from_cdr(data)
    slow, reason_slow = tw.trajectory_arrays_from_msg(deserialize_message(data, MultiDOFJointTrajectory))
    assert reason == reason_slow == ""
    assert fast.keys() == slow.keys()
    for key in fast:
        assert np.array_equal(fast[key], slow[key]), key
    back, _ = wire.msg_to_trajectory(data)
    via_objects, _ = wire.msg_to_trajectory(deserialize_message(data, MultiDOFJointTrajectory))
    assert back.sample(1.2345) == via_objects.sample(1.2345)


@pytest.mark.parametrize("label,msg,expected", list(_bad_trajectory_msgs()),
                         ids=lambda v: v if isinstance(v, str) else "")
def test_malformed_serialized_trajectory_refused_with_the_same_reason(label, msg, expected):
    value, reason = wire.msg_to_trajectory(serialize_message(msg))
    assert value is None and expected in reason, reason
    value, reason = wire.msg_to_trajectory(b"\x00\x01\x00\x00garbage")
    assert value is None and "malformed trajectory" in reason


def test_a_big_serialized_trajectory_is_read_without_a_python_object_per_point():
    """Finding 7: rclpy's deserialization of a 30k-90k point trajectory blocked the controller for
    seconds; the planner's layout is now read with numpy views (the fast path is taken)."""
    traj = _trajectory("sinusoid", "forward", start_time=0.0, duration=100.0)     # 100k samples
    data = serialize_message(wire.trajectory_to_msg(traj))
    columns = tw._fast_cdr_columns(data)
    assert columns is not None and columns[0].size == 100_001
    back, reason = wire.msg_to_trajectory(data)
    assert reason == "" and len(back) == 100_001
    for t in (0.0, 12.3456, 99.9985):
        a, b = traj.sample(t), back.sample(t)
        assert ((a.x, a.y, a.dx, a.dy, a.ddx, a.ddy, a.dddx, a.dddy)
                == (b.x, b.y, b.dx, b.dy, b.ddx, b.ddy, b.dddx, b.dddy))


# --------------------------------------------------------------------------- reference spec
def test_spec_rebuilds_the_headless_trajectory_bit_for_bit():
    params = {"amplitude": 0.5, "angular_frequency": 2.0}
    ref = build_reference("trajectory", "sinusoid", params, 0.25, "backward", wheelbase=1.0,
                          sample_period=0.001, duration=600.0)
    head = ref.window(0, ref_spec.HEAD_SAMPLES)
    text = ref_spec.trajectory_spec("sinusoid", params, 0.25, "backward", 600.0, 0.001, 1.0, ref, head)
    back, reason = ref_spec.spec_to_trajectory(text)
    assert reason == "" and len(back) == len(ref) == 599_751
    for t in (0.0, 0.25, 0.2505, 100.0001, 599.9999, 600.0, 1e4):
        assert back.sample(t) == ref.sample(t)
    received, _ = wire.msg_to_trajectory(serialize_message(wire.trajectory_to_msg(head)))
    assert ref_spec.is_head_of(received, back) and not ref_spec.is_head_of(received, ref)   # ref has no spec
    other, _ = wire.msg_to_trajectory(serialize_message(wire.trajectory_to_msg(ref.window(0, 100))))
    assert not ref_spec.is_head_of(other, back)
    # Same timing, another curve (re-parameterised planner): not the head of the spec in use.
    bigger = build_reference("trajectory", "sinusoid", {"amplitude": 0.7, "angular_frequency": 2.0}, 0.25,
                             "backward", wheelbase=1.0, sample_period=0.001, duration=600.0)
    moved, _ = wire.msg_to_trajectory(
        serialize_message(wire.trajectory_to_msg(bigger.window(0, ref_spec.HEAD_SAMPLES))))
    assert not ref_spec.is_head_of(moved, back)


def test_a_lazy_table_is_probed_for_the_workspace_and_finiteness():
    """A spec'd trajectory has no columns to scan: it is probed (review of issue 9: a line at
    100 m/s for 100 s passed the controller's workspace check)."""
    from car_common.bounds import DEFAULT_BOUNDS, reference_points_problem

    far = build_reference("trajectory", "line", {"speed": 100.0}, 0.0, "forward", wheelbase=1.0,
                          sample_period=0.001, duration=100.0)
    assert "outside the workspace" in reference_points_problem(DEFAULT_BOUNDS, far)
    near = build_reference("trajectory", "line", {"speed": 1.0}, 0.0, "forward", wheelbase=1.0,
                           sample_period=0.001, duration=100.0)
    assert reference_points_problem(DEFAULT_BOUNDS, near) == ""
    assert near.nodes_held == 0   # probing evaluates no chunk


@pytest.mark.parametrize("text,expected", [
    ("not json", "malformed reference spec"),
    ("[1, 2]", "not a car_like_robot/reference_spec/1"),
    ('{"format": "car_like_robot/reference_spec/1", "kind": "path"}', "kind must be trajectory"),
    ('{"format": "car_like_robot/reference_spec/1", "kind": "trajectory", "curve": "line"}', "spec lacks"),
])
def test_malformed_spec_refused_with_reason(text, expected):
    value, reason = ref_spec.spec_to_trajectory(text)
    assert value is None and expected in reason, reason


def test_spec_with_bad_values_is_refused_not_raised():
    ref = build_reference("trajectory", "line", {}, wheelbase=1.0, sample_period=0.01, duration=1.0)
    good = ref_spec.trajectory_spec("line", {}, 0.0, "forward", 1.0, 0.01, 1.0, ref, ref.window(0, 10))
    import json

    for key, value, expected in (("params", {"bogus": 1}, "bogus"), ("sample_period", -1.0, "sample_period"),
                                 ("samples", 7, "spec says 7 samples"), ("curve", "spiral", "spiral")):
        spec = json.loads(good)
        spec[key] = value
        back, reason = ref_spec.spec_to_trajectory(json.dumps(spec))
        assert back is None and expected in reason, reason
