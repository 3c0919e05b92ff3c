"""References whose cost does not grow with the run (issue 9, finding 7), at topic level.

A planner and a controller in separate processes, this test publishing states: a ten-minute
reference (600k samples at 1 kHz) is answered at once, bit for bit as the headless run answers it,
and a big trajectory from a foreign planner (no spec) is still taken in and interpolated.
"""
from __future__ import annotations

import math
import time

import pytest
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from car_common.frames import through_quaternion
from car_common.ros.codecs import make_joint_states, make_odom, parse_drive_cmd, time_to_ns
from car_common.types import Measurement
from car_control.nodes.controller_node import LATCHED, STATE_QOS
from car_control.nodes.controller_params import controller_arguments
from car_control.nodes.planner_node import planner_arguments
from car_control.nodes.reference_wire import trajectory_to_msg
from car_control.reference.kinds import build_reference
from car_control.strategies import make_strategy

pytestmark = pytest.mark.ros
START_TIMEOUT = 60.0   # s, only stops a hung test (before the fix the planner needed minutes)
STRATEGY = "approximate_linearization"


class Loop:
    """The simulator's side of the wire: publishes states, collects the commands."""

    def __init__(self, client):
        self.client = client
        node = client.node
        self.odom_pub = node.create_publisher(Odometry, "odom", STATE_QOS)
        self.js_pub = node.create_publisher(JointState, "joint_states", STATE_QOS)
        self.commands: dict[int, tuple[float, float]] = {}
        self.cmd_sub = node.create_subscription(JointState, "drive_cmd", self._on_cmd, STATE_QOS)

    def _on_cmd(self, msg: JointState) -> None:
        parsed, _ = parse_drive_cmd(msg)
        if parsed is not None:
            self.commands[time_to_ns(msg.header.stamp)] = (parsed.drive_velocity, parsed.steering_rate)

    def answer(self, stamp_ns: int, state: tuple[float, float, float, float]) -> tuple[float, float]:
        m = Measurement(*state, 0.0, 0.0, 0.0, 0.0)
        assert self.client.spin_until(lambda: self.odom_pub.get_subscription_count() >= 1
                                      and self.js_pub.get_subscription_count() >= 1
                                      and self.cmd_sub.get_publisher_count() >= 1, START_TIMEOUT)
        # Re-sent every second while unanswered, as the lockstep simulator does (the controller
        # answers a stamp once and a repeat from its cache): an answer sent before the controller's
        # writer had matched this client is not lost for good.
        deadline = time.monotonic() + START_TIMEOUT
        while stamp_ns not in self.commands and time.monotonic() < deadline:
            self.odom_pub.publish(make_odom(stamp_ns, m))
            self.js_pub.publish(make_joint_states(stamp_ns, m, 1.0))
            self.client.spin_until(lambda: stamp_ns in self.commands, 1.0)
        assert stamp_ns in self.commands, f"no command answering the state at {stamp_ns} ns"
        return self.commands[stamp_ns]


def _headless(reference, stamp_ns: int, state) -> tuple[float, float]:
    seen = (state[0], state[1], through_quaternion(state[2]), state[3])
    out = make_strategy(STRATEGY, 1.0, {}).safe_command(stamp_ns * 1e-9, seen, reference)
    return out.drive_velocity, out.steering_rate


@pytest.mark.slow
def test_a_ten_minute_reference_is_answered_as_headless_from_the_first_state(ros_client, processes):
    """Before: the planner built and packed 600k samples (minutes, ~1.6 GB) and the controller
    took seconds to unpack them, answering the first states with zero commands (reference
    missing). Now the first state, and one late in the run, get the headless command exactly."""
    processes.start_node("planner", planner_arguments("trajectory", "sinusoid", {}, duration=600.0,
                                                      sample_period=0.001, use_sim_time=False))
    processes.start_node("controller", controller_arguments(STRATEGY, {}, reference_timeout=30.0,
                                                            use_sim_time=False))
    loop = Loop(ros_client)
    reference = build_reference("trajectory", "sinusoid", {}, wheelbase=1.0, sample_period=0.001, duration=600.0)
    for stamp, state in ((0, (0.0, 0.0, 0.0, 0.0)), (1_000_000, (0.001, 0.002, 0.5, 0.01)),
                         (599_999_000_000, (599.9, 0.1, 0.2, 0.0))):
        ros = loop.answer(stamp, state)
        assert ros == _headless(reference, stamp, state), stamp
        assert ros != (0.0, 0.0)
    processes.check_alive()


@pytest.mark.slow
def test_a_big_foreign_trajectory_is_taken_in_and_interpolated(ros_client, processes):
    """A trajectory from another planner (no reference_spec), 60k samples: the controller reads it
    (numpy views of the CDR, not 60k Python objects) and tracks it as the table it received."""
    reference = build_reference("trajectory", "circle", {"radius": 2.0}, wheelbase=1.0, sample_period=0.001,
                                duration=60.0)
    table = reference.window(0, len(reference))
    pub = ros_client.node.create_publisher(MultiDOFJointTrajectory, "reference_trajectory", LATCHED)
    pub.publish(trajectory_to_msg(table))
    processes.start_node("controller", controller_arguments(STRATEGY, {}, reference_timeout=30.0,
                                                            use_sim_time=False))
    loop = Loop(ros_client)
    for stamp, state in ((500_000, (0.0, 0.0, 0.0, 0.0)), (59_000_000_000, (1.0, 3.0, 2.0, 0.3))):
        ros = loop.answer(stamp, state)
        expected = _headless(table, stamp, state)
        assert all(math.isclose(a, b, rel_tol=0, abs_tol=1e-12) for a, b in zip(ros, expected)), (stamp, ros, expected)
        assert ros != (0.0, 0.0)
    processes.check_alive()
