"""The QoS profiles of the topic contract (docs/design.md, "QoS"), defined once."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: The 1 kHz streams the simulator publishes (odom, joint_states, /clock) and drive_cmd: reliable,
#: and deep enough that a subscriber off the control loop (the recorder) may lag by seconds
#: without losing a message.
STREAM_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

#: What the controller subscribes the state with: reliable; a realtime backlog of 100 states (0.1 s
#: at 1 kHz) is the most it will ever want to drain.
STATE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

#: References (trajectory, path, goal, spec): the last one is kept for late joiners.
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
