"""A client written only against the topics: no project imports (rclpy and standard messages only).

Publishes a goal on ``goal_pose`` (latched, as RViz's "2D Goal Pose" does) and watches ``odom``
until the car is parked there. Exit code 0 when parked within the tolerances, 1 otherwise.
Usage: python topic_only_client.py X Y THETA TIMEOUT_S
"""
import math
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def main() -> int:
    gx, gy, gth, timeout = (float(v) for v in sys.argv[1:5])
    rclpy.init()
    node = rclpy.create_node("topic_only_client")
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(PoseStamped, "goal_pose", latched)
    goal = PoseStamped()
    goal.header.frame_id = "odom"
    goal.pose.position.x, goal.pose.position.y = gx, gy
    goal.pose.orientation.z, goal.pose.orientation.w = math.sin(gth / 2), math.cos(gth / 2)
    pub.publish(goal)
    last = {}

    def on_odom(msg):
        p = msg.pose.pose
        q = p.orientation
        yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
        last.update(x=p.position.x, y=p.position.y, yaw=yaw, v=msg.twist.twist.linear.x,
                    t=msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

    node.create_subscription(Odometry, "odom", on_odom, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + timeout
    parked_since = None
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        if not last:
            continue
        err = math.hypot(last["x"] - gx, last["y"] - gy)
        dth = abs(math.remainder(last["yaw"] - gth, 2 * math.pi))
        if err < 0.05 and dth < 0.05 and abs(last["v"]) < 1e-3:
            parked_since = parked_since or last["t"]
            if last["t"] - parked_since > 1.0:
                print(f"parked: error {err:.4f} m, heading {dth:.4f} rad at sim time {last['t']:.2f} s")
                return 0
        else:
            parked_since = None
    print(f"not parked within {timeout} s: last {last}")
    return 1


if __name__ == "__main__":
    sys.exit(main())
