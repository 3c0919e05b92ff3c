"""The ROS closed loop at topic level: every node in its own process.

- every chapter scenario run over ROS in lockstep gives the trajectory.csv of its headless run;
- a strategy switch in the middle of a run (trajectory tracking -> parking at a goal) works;
- a client written only against the topics publishes a goal and sees the car park.
"""
import argparse
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from car_tools.headless import run_headless
from car_tools.placement import supported
from car_tools.ros_run import controller_args, planner_args, run_ros, simulator_args
from car_tools.scenario import load_scenario

pytestmark = pytest.mark.ros
HERE = Path(__file__).resolve().parent
CHAPTER = ["fig05_approxlin_sinusoid", "fig09_dynfl_chained_sinusoid", "fig12_dynfl_circle", "fig16_dynfl_eight",
           "fig20_smooth_tv_eta2", "fig27_smooth_tv_eta4", "fig34_nonsmooth_tv_I", "fig41_nonsmooth_tv_II"]
# CI time: the first 4 s of each scenario, and fig34 in full (its nonsmooth law samples k at
# multiples of 2 pi s, so a full run exercises every switch). `car run` vs `car run --headless`
# on the full scenarios is in the issue note.
FULL = {"fig34_nonsmooth_tv_I"}


def read_csv(path: Path) -> np.ndarray:
    data = np.genfromtxt(path, delimiter=",", names=True)
    assert data.dtype.names[:7] == ("t", "x", "y", "theta", "phi", "v1", "v2")  # reference/error columns after
    return data


# Every scenario runs placed as `car run` places it (the loop on one CPU, SCHED_BATCH); fig05 also
# with default scheduling: placement must not change a number, so fig05 must equal its headless
# run exactly both ways.
CASES = [(name, "auto") for name in CHAPTER] + [("fig05_approxlin_sinusoid", "none")]


@pytest.mark.slow  # 12-50 s each on the loaded 2-core machine
@pytest.mark.parametrize("name,placement", CASES)
def test_ros_lockstep_run_equals_headless_run(name, placement, tmp_path, ros_domain_id):
    overrides = [] if name in FULL else ["duration=4.0"]
    scenario = load_scenario(name, overrides)
    run_headless(scenario, tmp_path / "headless", figures=False)
    # domain_check=0: the test's domain is private (the check has tests of its own in test_run_cmd).
    args = argparse.Namespace(mode="lockstep", domain_id=ros_domain_id, no_figures=True, quiet=True, timeout=600,
                              placement=placement, domain_check=0.0)
    metrics = run_ros(scenario, tmp_path / "ros", args)
    assert metrics["run"]["states_without_joint_states"] == metrics["run"]["states_without_command"] == 0
    assert metrics["run"]["placement_problems"] == []
    if placement == "none" or not supported():
        assert metrics["run"]["placement"] == "default scheduling"
    else:
        assert "SCHED_BATCH" in metrics["run"]["placement"]
    a, b = read_csv(tmp_path / "ros" / "trajectory.csv"), read_csv(tmp_path / "headless" / "trajectory.csv")
    assert len(a) == len(b) == scenario.steps + 1
    for column in a.dtype.names:
        assert np.max(np.abs(a[column] - b[column])) <= 1e-6, column
        if name == "fig05_approxlin_sinusoid":
            assert np.array_equal(a[column], b[column]), column
    assert (tmp_path / "ros" / "bag" / "metadata.yaml").is_file()


def _set_parameter(client, node_name: str, name: str, value) -> tuple[bool, str]:
    cli = client.node.create_client(SetParameters, f"/{node_name}/set_parameters")
    assert cli.wait_for_service(timeout_sec=20.0)
    future = cli.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
    assert client.spin_until(future.done, 20.0)
    result = future.result().results[0]
    return result.successful, result.reason


def test_strategy_switch_mid_run_from_tracking_to_parking(processes, ros_client):
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import DurabilityPolicy

    # Starts 0.3 m off the line (--set initial_state replaces fig05's initial_chained). lambda1 = 2,
    # not fig05's 5: a gentler law for this start (its first steps still meet the 100 rad/s
    # steering-rate bound of car_common.bounds, saturated as headless would be).
    scenario = load_scenario("fig05_approxlin_sinusoid", [
        "duration=40.0", "control_period=0.002", "initial_state=[0.0, 0.3, 0.0, 0.0]",
        "reference.curve=line", "reference.params={speed: 0.5}", "strategy.gains={lambda1: 2.0}"])
    processes.start_node("planner", planner_args(scenario))
    processes.start_node("controller", controller_args(scenario, "lockstep") + [
        "-p", "smooth_time_varying.heat:=eta4", "-p", "smooth_time_varying.k_u1:=5.0"])
    processes.start_node("simulator", simulator_args(scenario, 1, "lockstep"))
    # The goal of the second phase, latched, 1.5 m ahead on the line.
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    goal_pub = ros_client.node.create_publisher(PoseStamped, "goal_pose", latched)
    goal = PoseStamped()
    goal.header.frame_id = "odom"
    goal.pose.position.x = 3.0
    goal.pose.orientation.w = 1.0
    goal_pub.publish(goal)
    state = {}

    def on_odom(msg):
        state.update(t=msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, x=msg.pose.pose.position.x,
                     y=msg.pose.pose.position.y, qz=msg.pose.pose.orientation.z, qw=msg.pose.pose.orientation.w,
                     v=msg.twist.twist.linear.x)

    ros_client.node.create_subscription(Odometry, "odom", on_odom, QoSProfile(depth=10))
    # Phase 1: tracking the line; its error shrinks.
    assert ros_client.spin_until(lambda: state.get("t", 0) > 3.0, 120.0), "the lockstep run did not start"
    assert abs(state["y"]) < 0.1
    ok, reason = _set_parameter(ros_client, "controller", "strategy", "no_such_law")
    assert not ok and "smooth_time_varying" in reason  # refused, listing the known strategies
    ok, reason = _set_parameter(ros_client, "controller", "strategy", "smooth_time_varying")
    assert ok, reason
    switched_at = state["t"]
    # Phase 2: the car parks at the goal.
    assert ros_client.spin_until(lambda: state.get("t", 0) > 39.0, 300.0)
    yaw = 2 * math.atan2(state["qz"], state["qw"])
    assert switched_at < 20.0
    assert math.hypot(state["x"] - 3.0, state["y"]) < 0.05, state
    assert abs(yaw) < 0.05 and abs(state["v"]) < 1e-3, state


def test_topic_only_client_parks_the_car_at_its_goal(processes, ros_env):
    scenario = load_scenario("fig27_smooth_tv_eta4", ["initial_state=[0.0, 0.0, 0.0, 0.0]"])
    processes.start_node("controller", controller_args(scenario, "lockstep"))
    # duration 0: the simulator runs until stopped; the later -p wins.
    processes.start_node("simulator", simulator_args(scenario, 1, "lockstep") + ["-p", "duration:=0.0"])
    client = subprocess.run([sys.executable, str(HERE / "topic_only_client.py"), "1.0", "0.5", "0.0", "240"],
                            env=ros_env, capture_output=True, text=True, timeout=300)
    assert client.returncode == 0, client.stdout + client.stderr
    assert "parked" in client.stdout
