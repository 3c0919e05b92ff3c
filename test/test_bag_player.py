"""car play: messages on their topics in log-time order, at --rate, with --clock, --topics,
--start-offset, --loop, and the recorded QoS (latched topics replayed latched)."""
from __future__ import annotations

import sys
import threading
import time

import pytest

pytest.importorskip("rclpy")
import rclpy  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from car_bag.player import play  # noqa: E402
from car_bag.writer import BagWriter  # noqa: E402
from car_tools.processes import wait_until  # noqa: E402

STEP_NS = 10_000_000
START_NS = 5_000_000_000
N = 200
LATCHED = {"history": "unknown", "depth": 0, "reliability": "reliable", "durability": "transient_local",
           "deadline": {"sec": 9223372036, "nsec": 854775807},
           "lifespan": {"sec": 9223372036, "nsec": 854775807}, "liveliness": "automatic",
           "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
           "avoid_ros_namespace_conventions": False}
VOLATILE = dict(LATCHED, durability="volatile")


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp("play") / "run"
    w = BagWriter(folder)
    w.add_topic("/odom", "nav_msgs/msg/Odometry", [VOLATILE])
    w.add_topic("/goal_pose", "geometry_msgs/msg/PoseStamped", [LATCHED])
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock", [VOLATILE])
    goal = PoseStamped()
    goal.pose.position.x = 3.0
    w.write("/goal_pose", serialize_message(goal), START_NS)
    for k in range(N):
        m = Odometry()
        m.pose.pose.position.x = float(k)
        w.write("/clock", serialize_message(Clock()), START_NS + k * STEP_NS + 1)
        w.write("/odom", serialize_message(m), START_NS + k * STEP_NS + 2)
    w.close()
    return folder


class Listener:
    def __init__(self, node):
        self.odom: list[tuple[float, float]] = []
        self.clock: list[int] = []
        self.goal: list[float] = []
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(Odometry, "/odom",
                                 lambda m: self.odom.append((time.monotonic(), m.pose.pose.position.x)),
                                 reliable)
        node.create_subscription(Clock, "/clock",
                                 lambda m: self.clock.append(m.clock.sec * 1_000_000_000 + m.clock.nanosec),
                                 reliable)
        self.latched_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node = node

    def subscribe_goal(self):
        self.node.create_subscription(PoseStamped, "/goal_pose",
                                      lambda m: self.goal.append(m.pose.position.x), self.latched_qos)


@pytest.fixture
def ros_node(ros_domain_id):
    rclpy.init()
    node = rclpy.create_node("play_listener")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield node
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()
        thread.join(2)


def test_cli_play_with_clock_and_rate(bag, ros_node, processes):
    listener = Listener(ros_node)
    proc = processes.start("play", [sys.executable, "-m", "car_tools.cli", "play", str(bag),
                                    "--rate", "2", "--clock", "--delay", "4"])
    # --delay: time for discovery before the first message (a loaded machine needs seconds);
    # the pacing itself (rate 2) is the benchmarks' business, not a timed assertion here.
    assert proc.wait(60) == 0
    wait_until(lambda: len(listener.odom) >= N and len(listener.clock) >= N + 1, 10.0)  # the last ones in flight
    assert [x for _, x in listener.odom] == [float(k) for k in range(N)]
    span = listener.odom[-1][0] - listener.odom[0][0]
    # Paced, not dumped: 2 s of log time at rate 2 cannot take less than ~1 s. No upper bound: how
    # much longer it takes depends on the machine's load (no timed assertions, issue 9).
    assert span > 0.8, f"2 s of log time at rate 2 took only {span:.2f} s"
    # /clock from the log times of the played messages (the bag's own /clock is not replayed)
    assert listener.clock == sorted(listener.clock)
    assert listener.clock[-1] == START_NS + (N - 1) * STEP_NS + 2
    assert len(listener.clock) == 2 * N + 1 - N  # odom + goal_pose, one clock each


def test_play_topics_offset_and_loop(bag, ros_node):
    listener = Listener(ros_node)
    count = play(ros_node, str(bag), rate=20.0, topics=["/odom"], start_offset=1.0, delay=1.0)
    time.sleep(0.3)
    assert count == N - 100
    assert [x for _, x in listener.odom] == [float(k) for k in range(100, N)]
    listener.odom.clear()
    played = play(ros_node, str(bag), rate=50.0, topics=["/odom"], start_offset=1.5, loop=True,
                  delay=0.0, should_stop=lambda: len(listener.odom) >= 120)
    assert played >= 120
    xs = [x for _, x in listener.odom]
    assert xs[:50] == [float(k) for k in range(150, N)] and xs[50:60] == [float(k) for k in range(150, 160)]


def test_latched_topic_is_replayed_latched(bag, ros_node):
    """TRANSIENT_LOCAL in the bag -> TRANSIENT_LOCAL on replay: a subscriber that joins after the
    message was played still receives it."""
    listener = Listener(ros_node)
    assert play(ros_node, str(bag), topics=["/goal_pose"], delay=0.0) == 1
    listener.subscribe_goal()
    assert wait_until(lambda: listener.goal == [3.0], 10.0)


def test_bad_arguments(bag, ros_node):
    with pytest.raises(ValueError, match="not in the bag"):
        play(ros_node, str(bag), topics=["/nope"], delay=0.0)
    from car_tools.cli import main
    assert main(["play", str(bag), "--rate", "0"]) == 2
