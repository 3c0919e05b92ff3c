"""The visualizer node at topic level (a separate process, this test an ordinary rclpy client), and
the bag of a short ``car run default`` read back: markers, transform and driven path, as Foxglove
would draw them (frames, counts, stamps, finite values)."""
from __future__ import annotations

import argparse
import math
import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from car_common import contract
from car_common.ros.codecs import make_joint_states, make_odom, time_to_ns
from car_common.ros.qos import LATCHED, STREAM_QOS
from car_common.types import Measurement
from car_control.nodes.reference_wire import goal_to_msg, path_to_msg
from car_control.reference.types import Goal
from car_tools.processes import NODE_MODULES
from car_tools.ros_run import RECORDED_TOPICS

pytestmark = pytest.mark.ros
START_TIMEOUT = 30.0  # s: a loaded 2-core machine starts Python + rclpy slowly
VIEW_TOPICS = (contract.MARKERS, contract.BASE_TRANSFORM, contract.DRIVEN_PATH)


def floats_of(msg) -> list[float]:
    """Every float field of a message, nested messages and arrays included."""
    out: list[float] = []
    if isinstance(msg, float):
        return [msg]
    if isinstance(msg, (list, tuple)) or (hasattr(msg, "tolist") and not hasattr(msg, "get_fields_and_field_types")):
        for item in (msg.tolist() if hasattr(msg, "tolist") else msg):
            out += floats_of(item)
        return out
    if hasattr(msg, "get_fields_and_field_types"):
        for name in msg.get_fields_and_field_types():
            out += floats_of(getattr(msg, name))
    return out


def check_view_messages(markers: list, transforms: list, paths: list) -> None:
    """Headers filled (frame odom), values finite, a Path's poses each with its own header."""
    for msg in transforms:
        assert msg.header.frame_id == "odom" and msg.child_frame_id == "base_link"
    for msg in paths:
        assert msg.header.frame_id == "odom" and msg.poses
        assert all(p.header.frame_id == "odom" for p in msg.poses)
        stamps = [time_to_ns(p.header.stamp) for p in msg.poses]
        assert stamps == sorted(stamps) and stamps[-1] == time_to_ns(msg.header.stamp)
    for msg in markers:
        assert msg.markers
        for m in msg.markers:
            assert m.header.frame_id == "odom" and m.ns
            assert time_to_ns(m.header.stamp) == time_to_ns(msg.markers[0].header.stamp)
    for msg in [*markers, *transforms, *paths]:
        values = floats_of(msg)
        assert values and all(math.isfinite(v) for v in values)


def test_bad_parameters_are_refused_naming_the_parameter_and_its_range(ros_env):
    for arg, text in (("rate:=0.0", "parameter 'rate' must be in (0, 1e3] Hz"),
                      ("wheelbase:=-1.0", "parameter 'wheelbase'"),
                      ("max_path_poses:=1", "parameter 'max_path_poses'")):
        run = subprocess.run([sys.executable, "-m", NODE_MODULES["visualizer"], "--ros-args", "-p", arg], env=ros_env,
                             capture_output=True, text=True, timeout=60)
        assert run.returncode == 2 and text in run.stderr, run.stderr


def test_it_draws_the_car_reference_and_goal_at_its_sim_time_rate(processes, ros_client):
    processes.start_node("visualizer", ["-p", "wheelbase:=0.5", "-p", "rate:=10.0", "-p", "path_spacing:=0.02"])
    node = ros_client.node
    got: dict[str, list] = {topic: [] for topic in VIEW_TOPICS}
    for msg_type, topic in ((MarkerArray, contract.MARKERS), (TransformStamped, contract.BASE_TRANSFORM),
                            (Path, contract.DRIVEN_PATH)):
        node.create_subscription(msg_type, topic, got[topic].append, 100)
    path_pub = node.create_publisher(Path, contract.REFERENCE_PATH, LATCHED)
    goal_pub = node.create_publisher(PoseStamped, contract.GOAL_POSE, LATCHED)
    odom_pub = node.create_publisher(Odometry, contract.ODOM, STREAM_QOS)
    joint_pub = node.create_publisher(JointState, contract.JOINT_STATES, STREAM_QOS)
    xs = [0.1 * i for i in range(40)]
    path_pub.publish(path_to_msg(xs, [0.0] * 40))
    goal_pub.publish(goal_to_msg(Goal(4.0, 0.0, 0.0)))
    ready = lambda: all(p.get_subscription_count() >= 1 for p in (odom_pub, joint_pub)) and all(  # noqa: E731
        node.count_publishers(t) >= 1 for t in VIEW_TOPICS)
    assert ros_client.spin_until(lambda: ready() or processes.check_alive(), START_TIMEOUT)
    ros_client.spin_for(1.0)   # the latched reference and goal reach it
    theta, phi = 0.1, 0.2
    # 0.3 s at 1 kHz, 1 m/s along the heading; one state is bad. In blocks of 100 states, all the
    # odometry first, then the joint states: a backlog taken one topic before the other still pairs.
    for block in (range(0, 100), range(100, 200), range(200, 301)):
        states = {k: Measurement(math.nan if k == 150 else 0.001 * k * math.cos(theta), 0.001 * k * math.sin(theta),
                                 theta, phi, 1.0, 0.0, 0.0, 0.0) for k in block}
        for k, m in states.items():
            odom_pub.publish(make_odom(k * 1_000_000, m))
        for k, m in states.items():
            joint_pub.publish(make_joint_states(k * 1_000_000, m, 1.0))
        ros_client.spin_for(0.05)
    assert ros_client.spin_until(lambda: all(len(got[t]) >= 4 for t in VIEW_TOPICS), 20.0), \
        {t: len(v) for t, v in got.items()}
    ros_client.spin_for(0.5)
    markers, transforms, paths = (got[t] for t in VIEW_TOPICS)
    # one frame per 0.1 s of sim time, stamped with the state drawn
    for msgs in (transforms, paths):
        assert [time_to_ns(m.header.stamp) for m in msgs] == [0, 100_000_000, 200_000_000, 300_000_000]
    check_view_messages(markers, transforms, paths)
    last = transforms[-1].transform
    assert (last.translation.x, last.translation.y) == pytest.approx((0.3 * math.cos(theta), 0.3 * math.sin(theta)))
    by_ns = {(m.ns, m.id): m for msg in markers for m in msg.markers}
    assert {("car", i) for i in range(5)} <= set(by_ns)
    front = by_ns[("car", 3)].pose.orientation
    assert 2 * math.atan2(front.z, front.w) == pytest.approx(theta + phi)
    line = by_ns[("reference", 0)]
    assert line.type == Marker.LINE_STRIP and [p.x for p in line.points] == pytest.approx(xs)
    goal = by_ns[("goal", 0)]
    assert goal.type == Marker.ARROW and goal.pose.position.x == 4.0
    # the driven path: a pose every 2 cm (the bad state skipped), each with its own stamp
    poses = paths[-1].poses
    assert 14 <= len(poses) <= 17 and poses[-1].pose.position.x == pytest.approx(0.3 * math.cos(theta))


@pytest.mark.slow  # a ROS run of 1 s of sim time: 15-30 s on the loaded 2-core machine
def test_the_bag_of_car_run_default_draws_markers_transform_and_paths(tmp_path, ros_domain_id):
    from car_bag.reader import deserialize, iter_messages, topics
    from car_tools.headless import run_headless
    from car_tools.ros_run import run_ros
    from car_tools.scenario import load_scenario

    assert set(VIEW_TOPICS) <= set(RECORDED_TOPICS)
    scenario = load_scenario("default", ["duration=1.0"])
    args = argparse.Namespace(mode="lockstep", domain_id=ros_domain_id, no_figures=True, quiet=True, timeout=600,
                              placement="auto", domain_check=0.0)
    metrics = run_ros(scenario, tmp_path / "ros", args)
    assert metrics["run"]["complete"]
    bag = tmp_path / "ros" / "bag"
    types = {name.lstrip("/"): info.type for name, info in topics(bag).items()}
    assert types[contract.MARKERS] == "visualization_msgs/msg/MarkerArray"
    assert types[contract.BASE_TRANSFORM] == "geometry_msgs/msg/TransformStamped"
    assert types[contract.DRIVEN_PATH] == "nav_msgs/msg/Path"
    got: dict[str, list] = {topic: [] for topic in VIEW_TOPICS}
    odom: dict[int, tuple[float, float]] = {}
    for message in iter_messages(bag, topics=["/" + t for t in (*VIEW_TOPICS, contract.ODOM)]):
        msg = deserialize(message)
        if message.topic.lstrip("/") == contract.ODOM:
            odom[time_to_ns(msg.header.stamp)] = (msg.pose.pose.position.x, msg.pose.pose.position.y)
        else:
            got[message.topic.lstrip("/")].append(msg)
    markers, transforms, paths = (got[t] for t in VIEW_TOPICS)
    # 20 Hz of sim time over [0, 1] s: every 50 ms from the first state the visualizer saw (t = 0
    # unless, on a loaded machine, DDS delivered the first states before its subscription matched)
    stamps = [time_to_ns(m.header.stamp) for m in transforms]
    period = 50_000_000
    assert len(stamps) >= 15 and stamps[-1] == 1_000_000_000, stamps
    assert all(b - a == period for a, b in zip(stamps[1:], stamps[2:])) and stamps[1] % period == 0, stamps
    assert [time_to_ns(m.header.stamp) for m in paths] == stamps
    assert [time_to_ns(m.markers[0].header.stamp) for m in markers] == stamps
    check_view_messages(markers, transforms, paths)
    drawn = [t for t in transforms if time_to_ns(t.header.stamp) in odom]
    assert len(drawn) >= 15
    for t in drawn:   # the transform is the recorded odometry of the same state
        assert (t.transform.translation.x, t.transform.translation.y) == odom[time_to_ns(t.header.stamp)]
    first = {(m.ns, m.id): m for m in markers[0].markers}
    assert {("car", 0), ("car", 3), ("reference_point", 0)} <= set(first)
    # The latched reference reaches the visualizer on its own: on a loaded machine after the first
    # state. It is drawn in the first frame after it arrived (then every reference_period).
    with_reference = [i for i, m in enumerate(markers) if any((k.ns, k.id) == ("reference", 0) for k in m.markers)]
    assert with_reference and with_reference[0] <= 5, with_reference
    frame = {(m.ns, m.id): m for m in markers[with_reference[0]].markers}
    assert frame[("reference_point", 0)].action == Marker.ADD
    assert len(frame[("reference", 0)].points) >= 100
    assert first[("car", 0)].scale.x == pytest.approx(1.4 * scenario.vehicle.wheelbase)
    assert len(paths[-1].poses) >= 2
    # The visualizer is off the loop: every state the bag holds is the headless run's.
    run_headless(scenario, tmp_path / "headless", figures=False)
    a, b = (np.genfromtxt(tmp_path / d / "trajectory.csv", delimiter=",", names=True) for d in ("ros", "headless"))
    rows = {round(t * 1000): i for i, t in enumerate(b["t"])}
    common = [(i, rows[round(t * 1000)]) for i, t in enumerate(a["t"]) if round(t * 1000) in rows]
    assert len(common) == len(a) >= 0.9 * len(b)
    ia, ib = (np.array(ix) for ix in zip(*common))
    for column in a.dtype.names:
        assert np.max(np.abs(a[column][ia] - b[column][ib])) <= 1e-6, column
