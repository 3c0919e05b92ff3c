"""Measure the lockstep loop against a trivial echo controller, and a bare rclpy ping-pong.

Both are measured in the same run, with this process as the client and a separate process
as the peer, so the ratio compares like with like:

- ping-pong: this process publishes ``ping`` (std_msgs/Header), a peer process echoes it on
  ``pong``; rate = round trips per second.
- lockstep: a ``simulator`` process in lockstep; this process is the echo controller (pairs
  ``odom`` and ``joint_states`` by stamp, read from the raw messages, and answers each state with a
  zero ``drive_cmd``);
  rate = simulator steps per second.
"""
from __future__ import annotations

import os
import struct
import sys
import time

from car_common.contract import CLOCK, DRIVE_CMD, JOINT_STATES, ODOM

ECHO_PEER = r'''
import rclpy, sys
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
rclpy.init()
node = rclpy.create_node("pong_peer")
qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(Header, "pong", qos)
node.create_subscription(Header, "ping", pub.publish, qos)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
'''


def _wait_matched(node, pub, count: int, timeout: float) -> bool:
    import rclpy
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pub.get_subscription_count() >= count:
            return True
        rclpy.spin_once(node, timeout_sec=0.05)
    return False


def ping_pong_rate(processes, seconds: float = 3.0) -> float:
    """Round trips per second between this process and an echo peer process."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Header

    processes.start("pong_peer", [sys.executable, "-c", ECHO_PEER])
    node = rclpy.create_node("ping_client")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Header, "ping", qos)
    state = {"n": 0, "t_end": 0.0, "done": False}
    msg = Header()

    def on_pong(m: Header) -> None:
        state["n"] += 1
        if time.monotonic() >= state["t_end"]:
            state["done"] = True
            return
        pub.publish(msg)

    node.create_subscription(Header, "pong", on_pong, qos)
    if not _wait_matched(node, pub, 1, 20.0):
        raise RuntimeError("ping-pong peer did not come up")
    time.sleep(0.5)  # let the peer's publisher match our subscription too
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    # warm-up round trip
    state["t_end"] = time.monotonic() + 0.5
    pub.publish(msg)
    while not state["done"]:
        executor.spin_once(timeout_sec=1.0)
    state.update(n=0, done=False)
    t0 = time.monotonic()
    state["t_end"] = t0 + seconds
    pub.publish(msg)
    while not state["done"]:
        executor.spin_once(timeout_sec=1.0)
    rate = state["n"] / (time.monotonic() - t0)
    executor.remove_node(node)
    node.destroy_node()
    processes.stop("pong_peer")
    return rate


def lockstep_rate(processes, steps: int = 5000, control_period: float = 0.001) -> float:
    """Simulator steps per second with this process as a zero-command echo controller."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from car_common.ros.codecs import make_drive_cmd
    from car_common.ros.loops import SubscriptionPoller

    duration = steps * control_period
    processes.start_node("simulator", ["-p", f"control_period:={control_period}", "-p", f"duration:={duration}",
                                       "-p", "wait_for_subscribers:=1", "-p", "mode:=lockstep"])
    node = rclpy.create_node("echo_controller")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(JointState, DRIVE_CMD, qos)
    pending: dict[int, int] = {}
    state = {"answered": 0, "first": None, "last": None, "last_stamp": -1}

    def on_state(data: bytes) -> None:
        stamp = struct.unpack_from("<iI", data, 4)
        stamp = stamp[0] * 1_000_000_000 + stamp[1]  # header.stamp, the first field of both messages
        if pending.pop(stamp, None) is None:
            pending[stamp] = 1
            return
        if stamp == state["last_stamp"]:
            return
        state["last_stamp"] = stamp
        now = time.monotonic()
        if state["first"] is None:
            state["first"] = now
        state["last"] = now
        state["answered"] += 1
        pub.publish(make_drive_cmd(stamp, 0.0, 0.0))

    subs = [node.create_subscription(Odometry, ODOM, on_state, qos, raw=True),
            node.create_subscription(JointState, JOINT_STATES, on_state, qos, raw=True)]
    # A /clock listener like every use_sim_time node has (serviced off the hot path).
    node.create_subscription(Clock, CLOCK, lambda msg: None,
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    poller = SubscriptionPoller(node, subs, executor)
    deadline = time.monotonic() + 60 + steps * 0.005
    sim = processes.procs[-1][1]
    while sim.poll() is None and time.monotonic() < deadline:
        poller.poll(0.2)
    poller.close()
    executor.remove_node(node)
    node.destroy_node()
    if state["answered"] < steps:
        raise RuntimeError(f"lockstep loop answered only {state['answered']} of {steps + 1} states")
    return (state["answered"] - 1) / (state["last"] - state["first"])


def main() -> int:
    import rclpy

    from car_tools.processes import ProcessGroup, ros_environment

    domain = int(os.environ.get("ROS_DOMAIN_ID", "57"))
    env = ros_environment(domain)
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    rclpy.init()
    try:
        with ProcessGroup(env) as procs:
            pp = ping_pong_rate(procs)
            print(f"ping-pong (2 processes, rclpy): {pp:8.0f} round trips/s")
            ls = lockstep_rate(procs)
            print(f"lockstep loop (simulator + echo controller): {ls:8.0f} steps/s")
            print(f"ratio lockstep / ping-pong: {ls / pp:.2f} (goal >= 0.6)")
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
