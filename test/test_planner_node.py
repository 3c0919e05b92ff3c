"""The planner node at topic level: a separate process, this test as an ordinary rclpy client."""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.parameter import Parameter
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory

from car_common.contract import REFERENCE_SPEC as SPEC_TOPIC
from car_control.nodes.planner_node import LATCHED, parse_curve_params, planner_arguments
from car_control.nodes.reference_wire import msg_to_goal, msg_to_path_points, msg_to_trajectory
from car_control.reference.kinds import build_reference
from car_control.reference.spec import HEAD_SAMPLES, is_head_of, spec_to_trajectory
from car_tools.processes import wait_until

START_TIMEOUT = 30.0  # s: a loaded 2-core machine starts Python + rclpy slowly


@pytest.fixture(scope="module")
def client(ros_domain_id):
    rclpy.init()
    node = rclpy.create_node("planner_test_client")
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def spin_until(node, predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        rclpy.spin_once(node, timeout_sec=0.05)
    return bool(predicate())


def set_parameters(node, target: str, values: dict, atomically: bool = False, timeout: float = 20.0):
    """Results of ``set_parameters`` (one per parameter, applied one by one) or, with
    ``atomically``, the single result of ``set_parameters_atomically`` (all checked together)."""
    srv, name = ((SetParametersAtomically, "set_parameters_atomically") if atomically
                 else (SetParameters, "set_parameters"))
    cli = node.create_client(srv, f"/{target}/{name}")
    try:
        assert spin_until(node, cli.service_is_ready, timeout), f"{target}/{name} not available"
        req = srv.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        future = cli.call_async(req)
        assert spin_until(node, future.done, timeout), f"{name} timed out"
        result = future.result()
        return [result.result] if atomically else result.results
    finally:
        node.destroy_client(cli)


class Inbox:
    """Latest messages of a topic."""

    def __init__(self, node, msg_type, topic, qos):
        self.msgs = []
        self.sub = node.create_subscription(msg_type, topic, self.msgs.append, qos)


def _wait_for_planner_diagnostics(client, processes) -> None:
    """The planner is up and has published once it reports on /diagnostics."""
    diags = Inbox(client, DiagnosticArray, "/diagnostics", 10)
    ok = spin_until(client, lambda: any(s.name == "planner" for m in diags.msgs for s in m.status)
                    or processes.check_alive(), START_TIMEOUT)
    client.destroy_subscription(diags.sub)
    assert ok, "planner did not report on /diagnostics"


def test_parse_curve_params():
    assert parse_curve_params("") == {}
    assert parse_curve_params('{"amplitude": 2}') == {"amplitude": 2}
    assert parse_curve_params("{amplitude: 2.0, speed: 1}") == {"amplitude": 2.0, "speed": 1}
    for bad in ("[1, 2]", "{a: 1", 3.0):
        with pytest.raises(ValueError, match="curve_params"):
            parse_curve_params(bad)


def test_late_subscriber_gets_latched_trajectory_then_changes_republish(client, processes):
    params = {"amplitude": 0.5, "angular_frequency": 2.0}
    processes.start_node("planner", planner_arguments("trajectory", "sinusoid", params, start_time=0.25,
                                                      duration=2.0, sample_period=0.01, direction="backward",
                                                      use_sim_time=False))
    _wait_for_planner_diagnostics(client, processes)
    # Subscribe only now: the latched (TRANSIENT_LOCAL) trajectory must still arrive.
    traj_in = Inbox(client, MultiDOFJointTrajectory, "reference_trajectory", LATCHED)
    assert spin_until(client, lambda: traj_in.msgs, START_TIMEOUT), "no latched reference_trajectory"
    received, reason = msg_to_trajectory(traj_in.msgs[-1])
    assert reason == ""
    lazy = build_reference("trajectory", "sinusoid", params, 0.25, "backward", wheelbase=1.0,
                           sample_period=0.01, duration=2.0)
    headless = lazy.window(0, len(lazy))   # 176 nodes: all of them fit in the published head
    assert np.array_equal(received.times_ns, headless.times_ns)
    assert received.start_time_ns == headless.start_time_ns and received.direction == -1
    for name in ("x", "y", "dx", "dy", "ddx", "ddy", "dtheta", "ddtheta"):
        assert np.array_equal(getattr(received, name), getattr(headless, name)), name
    assert np.max(np.abs(received.theta - headless.theta)) < 1e-12

    # A parameter change rebuilds and republishes (here: a different kind, on its own topic).
    goal_in = Inbox(client, PoseStamped, "goal_pose", LATCHED)
    results = set_parameters(client, "planner", {"reference_kind": "goal", "goal": [1.0, -2.0, 0.5]},
                             atomically=True)
    assert all(r.successful for r in results), [r.reason for r in results]
    assert spin_until(client, lambda: goal_in.msgs and msg_to_goal(goal_in.msgs[-1])[0].x == 1.0, 20.0)
    goal, _ = msg_to_goal(goal_in.msgs[-1])
    assert (goal.x, goal.y) == (1.0, -2.0) and abs(goal.theta - 0.5) < 1e-15

    path_in = Inbox(client, Path, "reference_path", LATCHED)
    # curve and curve_params only make sense together: set them atomically.
    results = set_parameters(client, "planner", {"reference_kind": "path", "curve": "circle",
                                                 "curve_params": "{radius: 2.0}"}, atomically=True)
    assert all(r.successful for r in results), [r.reason for r in results]
    assert spin_until(client, lambda: path_in.msgs, 20.0), "no reference_path after the change"
    (xs, ys), _ = msg_to_path_points(path_in.msgs[-1])
    assert max(abs(math.hypot(x, y - 2.0) - 2.0) for x, y in zip(xs, ys)) < 1e-9  # circle R=2, centre (0, 2)
    processes.check_alive()


def test_bad_parameters_refused_naming_the_parameter(client, processes):
    processes.start_node("planner", ["-p", "reference_kind:=goal", "-p", "goal:=[1.0, 2.0, 0.0]"])
    _wait_for_planner_diagnostics(client, processes)
    cases = [
        ({"duration": -1.0}, ["duration", "> 0"]),
        ({"duration": float("nan")}, ["duration", "> 0"]),
        ({"sample_period": 0.0}, ["sample_period", "[1e-6, 1]"]),
        ({"start_time": float("nan")}, ["start_time", ">= 0"]),
        ({"curve": "spiral"}, ["curve", "sinusoid", "circle"]),
        ({"direction": "sideways"}, ["direction", "forward", "backward"]),
        ({"reference_kind": "wish"}, ["reference_kind", "trajectory", "path", "goal"]),
        ({"goal": [1.0, float("nan"), 0.0]}, ["goal", "3 numbers, each finite"]),
        ({"goal": [1e300, 0.0, 0.0]}, ["goal", "workspace", "1000 m"]),
        ({"wheelbase": 0.0}, ["wheelbase", "> 0"]),
        ({"curve_params": "{radius: 1"}, ["curve_params", "mapping"]),
    ]
    for values, words in cases:
        (result,) = set_parameters(client, "planner", values)
        assert not result.successful, values
        for word in words:
            assert word in result.reason, (values, result.reason)
    # Valid on its own but not for the curve: refused with the curve's reason.
    (result,) = set_parameters(client, "planner", {"reference_kind": "trajectory", "curve": "circle",
                                                   "curve_params": "{radius: -1.0}"}, atomically=True)
    assert not result.successful and "circle.radius" in result.reason, result.reason
    processes.check_alive()  # refusals never crash the node


def test_bad_value_at_start_up_exits_with_message(processes, tmp_path):
    proc = processes.start_node("planner", ["-p", "duration:=-2.0"], name="bad_planner")
    assert wait_until(lambda: proc.poll() is not None, START_TIMEOUT)
    assert proc.returncode == 2
    processes.stop_all()
    log = (tmp_path / "logs" / "bad_planner.log").read_text()
    assert "duration" in log and "> 0" in log


def test_a_ten_minute_trajectory_is_published_bounded_and_exact(client, processes):
    """Finding 7: the planner of a 600 s run at 1 kHz (600k samples) used to build and publish all
    of them in one message (minutes, GBs). Now it publishes a bounded head of the table and a spec
    from which the controller rebuilds the very object the headless runner samples."""
    processes.start_node("planner", planner_arguments("trajectory", "sinusoid", {}, duration=600.0,
                                                      sample_period=0.001, use_sim_time=False))
    traj_in = Inbox(client, MultiDOFJointTrajectory, "reference_trajectory", LATCHED)
    spec_in = Inbox(client, String, SPEC_TOPIC, LATCHED)
    assert spin_until(client, lambda: (traj_in.msgs and spec_in.msgs) or processes.check_alive(),
                      START_TIMEOUT), "no latched reference_trajectory and reference_spec"
    assert len(traj_in.msgs[-1].points) == HEAD_SAMPLES      # bounded, whatever the duration
    rebuilt, reason = spec_to_trajectory(spec_in.msgs[-1].data)
    assert reason == "" and len(rebuilt) == 600_001
    head, _ = msg_to_trajectory(traj_in.msgs[-1])
    assert is_head_of(head, rebuilt)
    headless = build_reference("trajectory", "sinusoid", {}, wheelbase=1.0, sample_period=0.001, duration=600.0)
    for t in (0.0, 0.0015, 1.0, 299.9995, 599.999, 600.0, 700.0):
        assert rebuilt.sample(t) == headless.sample(t)
    for t in (0.0, 0.5, 1.9975):     # the head: the first nodes (theta via a quaternion; last node one-sided)
        a, b = head.sample(t), headless.sample(t)
        assert dataclasses.replace(a, theta=0.0) == dataclasses.replace(b, theta=0.0)
        assert abs(a.theta - b.theta) < 1e-15
    processes.check_alive()
