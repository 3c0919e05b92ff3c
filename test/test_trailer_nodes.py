"""The simulator, controller and visualizer nodes towing trailers, at topic level (each node its own process)."""
import subprocess

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from car_common.ros.codecs import make_joint_states, make_odom, time_to_ns
from car_common.types import Measurement
from car_tools.processes import node_command

pytestmark = pytest.mark.ros
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def test_simulator_publishes_the_hitch_angles_on_joint_states(processes, ros_client):
    processes.start_node("simulator", ["-p", "initial_state:=[0.0, 0.0, 0.3, 0.0]", "-p", "trailers:=[1.0, 0.8]",
                                       "-p", "initial_trailer_headings:=[0.1, -0.1]", "-p", "control_period:=0.01"])
    seen: list[JointState] = []
    ros_client.node.create_subscription(JointState, "joint_states", seen.append, RELIABLE)
    assert ros_client.spin_until(lambda: seen, 30.0), "no joint_states"
    msg = seen[0]
    assert list(msg.name) == ["steering", "rear_wheel", "hitch_1", "hitch_2"]
    assert list(msg.position[2:]) == pytest.approx([0.3 - 0.1, 0.1 + 0.1], abs=1e-15)
    assert list(msg.velocity[2:]) == [0.0, 0.0] and time_to_ns(msg.header.stamp) == 0


@pytest.mark.parametrize("args,name", [
    (["-p", "trailers:=[0.0]"], "trailers"),
    (["-p", "trailers:=[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]"], "trailers"),
    (["-p", "trailers:=[1.0]", "-p", "model:=front_drive"], "trailers"),
    (["-p", "trailers:=[1.0, 1.0]", "-p", "initial_trailer_headings:=[0.1]"], "initial_trailer_headings"),
])
def test_simulator_refuses_bad_trailer_parameters(ros_env, args, name):
    proc = subprocess.run(node_command("simulator", args), env=ros_env, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2, proc.stderr
    assert f"'{name}'" in proc.stderr and ("must be" in proc.stderr or "need" in proc.stderr), proc.stderr


def test_controller_refuses_six_trailers(ros_env):
    proc = subprocess.run(node_command("controller", ["-p", "trailers:=[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]"]),
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "'trailers'" in proc.stderr, proc.stderr


def test_controller_drops_joint_states_without_hitches_and_answers_those_with(processes, ros_client):
    from diagnostic_msgs.msg import DiagnosticArray

    processes.start_node("controller", ["-p", "trailers:=[1.0]", "-p", "use_sim_time:=false",
                                        "-p", "reference_timeout:=0.2"])
    node = ros_client.node
    from nav_msgs.msg import Odometry
    odom_pub = node.create_publisher(Odometry, "odom", RELIABLE)
    js_pub = node.create_publisher(JointState, "joint_states", RELIABLE)
    commands: list[JointState] = []
    diagnostics: list[dict] = []
    node.create_subscription(JointState, "drive_cmd", commands.append, RELIABLE)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda msg: diagnostics.extend(
        {kv.key: kv.value for kv in s.values} for s in msg.status if s.name == "controller"), 50)
    assert ros_client.spin_until(lambda: odom_pub.get_subscription_count() and js_pub.get_subscription_count()
                                 and node.count_publishers("drive_cmd") and diagnostics, 30.0)
    m = Measurement(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    odom_pub.publish(make_odom(1_000_000, m))
    js_pub.publish(make_joint_states(1_000_000, m, 1.0))            # no hitch_1: dropped, never answered
    assert ros_client.spin_until(lambda: any(int(d.get("dropped_joint_states_without_hitches", "0")) >= 1
                                             for d in diagnostics), 15.0)
    with_hitch = make_joint_states(2_000_000, m, 1.0)
    with_hitch.name = ["steering", "rear_wheel", "hitch_1"]
    with_hitch.position = [0.0, 0.0, 0.2]
    with_hitch.velocity = [0.0, 0.0, 0.0]
    odom_pub.publish(make_odom(2_000_000, m))
    js_pub.publish(with_hitch)
    assert ros_client.spin_until(lambda: any(time_to_ns(c.header.stamp) == 2_000_000 for c in commands), 15.0)
    assert not any(time_to_ns(c.header.stamp) == 1_000_000 for c in commands)
    processes.check_alive()


def test_visualizer_draws_the_trailers(processes, ros_client):
    from visualization_msgs.msg import MarkerArray

    frames: list[MarkerArray] = []
    sub = ros_client.node.create_subscription(MarkerArray, "markers", frames.append, 10)
    processes.start_node("visualizer", ["-p", "trailers:=[1.0]", "-p", "use_sim_time:=false"])
    # the visualizer draws a state once (the simulator re-publishes it unchanged): listen before it comes
    assert ros_client.spin_until(lambda: sub.get_publisher_count() >= 1, 30.0)
    ros_client.spin_for(1.0)
    processes.start_node("simulator", ["-p", "trailers:=[1.0]", "-p", "initial_trailer_headings:=[-0.3]",
                                       "-p", "control_period:=0.01"])
    assert ros_client.spin_until(lambda: any(m.ns == "trailers" for f in frames for m in f.markers), 30.0)
    trailer = [m for f in frames for m in f.markers if m.ns == "trailers"]
    assert {m.id for m in trailer} == {0, 1, 2, 3, 4}
