"""Test helper process: publishes a known, deterministic stream for the recorder tests.

At ``--rate`` Hz for ``--count`` ticks it publishes, per tick k (time t_k = k / rate):
``/clock`` (if --clock), ``odom``, ``joint_states`` and ``drive_cmd``, all stamped t_k, with
values that are functions of k only (see ``make_messages``), plus ``--latched`` topics published
once before the first tick with TRANSIENT_LOCAL durability. It waits until every topic has
``--subscribers`` subscribers (or, with ``--wait TOPIC=N``, each named topic N) before the first
tick, then writes a JSON summary to ``--out``.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

START_NS = 1_000_000_000  # sim time of tick 0


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def tick_ns(k: int, rate: float) -> int:
    return START_NS + int(round(k * 1e9 / rate))


def make_messages(k: int, rate: float) -> dict[str, object]:
    """The messages of tick ``k`` by relative topic name (deterministic in k)."""
    ns = tick_ns(k, rate)
    t = (ns - START_NS) * 1e-9
    odom = Odometry()
    odom.header.stamp = stamp(ns)
    odom.header.frame_id = "odom"
    odom.child_frame_id = "base_link"
    theta = 0.3 * t
    odom.pose.pose.position.x = math.cos(t)
    odom.pose.pose.position.y = math.sin(t)
    odom.pose.pose.orientation.z = math.sin(0.5 * theta)
    odom.pose.pose.orientation.w = math.cos(0.5 * theta)
    odom.twist.twist.linear.x = 1.0 + 0.001 * k
    joints = JointState()
    joints.header.stamp = stamp(ns)
    joints.name = ["steering", "rear_wheel"]
    joints.position = [0.2 * math.sin(t), 3.0 * t]
    joints.velocity = [0.2 * math.cos(t), 3.0]
    cmd = JointState()
    cmd.header.stamp = stamp(ns)
    cmd.name = ["drive", "steering"]
    cmd.velocity = [1.0 + 0.001 * k, -0.5 + 0.0001 * k]
    return {"odom": odom, "joint_states": joints, "drive_cmd": cmd}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--rate", type=float, default=100.0)
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--clock", action="store_true")
    parser.add_argument("--latched", action="store_true")
    parser.add_argument("--subscribers", type=int, default=1)
    parser.add_argument("--wait", action="append", default=[], metavar="TOPIC=N",
                        help="wait for N subscribers on TOPIC (odom, joint_states, drive_cmd, /clock) instead "
                             "of --subscribers on every topic; repeatable")
    parser.add_argument("--depth", type=int, default=1000)
    parser.add_argument("--start-delay", type=float, default=0.0, help="s to wait before the first tick")
    parser.add_argument("--linger", type=float, default=1.0, help="s to stay alive at the end")
    parser.add_argument("--out", default="")
    args, ros_args = parser.parse_known_args(argv)
    rclpy.init(args=[sys.argv[0], *ros_args])
    node = rclpy.create_node("bag_publisher")
    reliable = QoSProfile(depth=args.depth, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pubs = {"odom": node.create_publisher(Odometry, "odom", reliable),
            "joint_states": node.create_publisher(JointState, "joint_states", reliable),
            "drive_cmd": node.create_publisher(JointState, "drive_cmd", reliable)}
    if args.clock:
        pubs["/clock"] = node.create_publisher(Clock, "/clock", reliable)
    latched_pubs = {}
    if args.latched:
        path = Path()
        path.header.frame_id = "odom"
        for i in range(5):
            pose = PoseStamped()
            pose.pose.position.x = float(i)
            path.poses.append(pose)
        goal = PoseStamped()
        goal.header.frame_id = "odom"
        goal.pose.position.x = 7.0
        latched_pubs["reference_path"] = (node.create_publisher(Path, "reference_path", latched), path)
        latched_pubs["goal_pose"] = (node.create_publisher(PoseStamped, "goal_pose", latched), goal)
        for pub, msg in latched_pubs.values():
            pub.publish(msg)
    wanted = {name: args.subscribers for name in pubs}
    if args.wait:
        wanted = {topic: int(n) for topic, n in (item.split("=", 1) for item in args.wait)}
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and any(pubs[name].get_subscription_count() < n
                                              for name, n in wanted.items()):
        rclpy.spin_once(node, timeout_sec=0.02)
    time.sleep(0.3 + args.start_delay)  # let the matched endpoints settle (reliable handshake)
    counts = {name: 0 for name in pubs}
    period = 1.0 / args.rate
    start = time.perf_counter()
    late = 0
    for k in range(args.count):
        target = start + k * period
        delay = target - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        else:
            late += 1
        if args.clock:
            pubs["/clock"].publish(Clock(clock=stamp(tick_ns(k, args.rate))))
            counts["/clock"] += 1
        for name, msg in make_messages(k, args.rate).items():
            pubs[name].publish(msg)
            counts[name] += 1
    elapsed = time.perf_counter() - start
    summary = {"counts": counts, "elapsed_s": elapsed, "late_ticks": late,
               "latched": sorted(latched_pubs), "rate": args.rate, "count": args.count}
    if args.out:
        with open(args.out, "w") as f:
            json.dump(summary, f)
    end = time.monotonic() + args.linger
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
