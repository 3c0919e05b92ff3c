"""The topic contract every node and tool shares (docs/design.md, "Topics"): names, joint names and
frame ids. Pure strings, no ROS; the QoS profiles that go with them are in :mod:`car_common.ros.qos`.

Relative names are resolved in the node's namespace (``ros2 run ... --ros-args -r __ns:=/car1``);
``/clock`` and ``/diagnostics`` are global by ROS convention.
"""
from __future__ import annotations

# --- the world's outputs (simulator -> controller, recorder) ------------------------------------
ODOM = "odom"                  #: nav_msgs/Odometry: rear-axle midpoint in ODOM_FRAME; v1, theta'
JOINT_STATES = "joint_states"  #: sensor_msgs/JointState: steering (phi, phi'), rear_wheel (angle, rate)
CLOCK = "/clock"               #: rosgraph_msgs/Clock: simulated time, one message per step
DIAGNOSTICS = "/diagnostics"   #: diagnostic_msgs/DiagnosticArray: counters of every node

# --- the decisions' outputs (controller -> simulator) -------------------------------------------
DRIVE_CMD = "drive_cmd"        #: sensor_msgs/JointState: velocity [v1, v2] of joints [drive, steering]
CMD_VEL = "cmd_vel"            #: geometry_msgs/Twist (TwistStamped: cmd_vel_stamped): unicycle-style command (teleop)
INITIAL_POSE = "initialpose"   #: geometry_msgs/PoseWithCovarianceStamped: teleport the car

# --- the planner's outputs (planner -> controller), latched -------------------------------------
REFERENCE_TRAJECTORY = "reference_trajectory"  #: trajectory_msgs/MultiDOFJointTrajectory, timed poses with derivatives
REFERENCE_PATH = "reference_path"              #: nav_msgs/Path, geometric path
GOAL_POSE = "goal_pose"                        #: geometry_msgs/PoseStamped, a posture to stabilize
REFERENCE_SPEC = "reference_spec"              #: std_msgs/String, JSON: how to sample the trajectory

# --- the visualizer's outputs (visualizer -> viewers, recorder), frame ODOM_FRAME -----------------
MARKERS = "markers"                #: visualization_msgs/MarkerArray: car body, wheels, reference, goal
BASE_TRANSFORM = "base_transform"  #: geometry_msgs/TransformStamped: ODOM_FRAME -> BASE_FRAME (no tf2 needed)
DRIVEN_PATH = "driven_path"        #: nav_msgs/Path: the path driven so far, decimated

# --- joint names -------------------------------------------------------------------------------
DRIVE_JOINT = "drive"          #: drive_cmd: the driving velocity v1 (m/s)
STEERING_JOINT = "steering"    #: drive_cmd and joint_states: steering angle phi (rad), rate v2 (rad/s)
REAR_WHEEL_JOINT = "rear_wheel"  #: joint_states: rear wheel angle (rad) and rate (rad/s)
#: joint_states of a car towing N trailers: hitch_1..hitch_N, positions beta_i (rad), velocities beta_i' (rad/s)
HITCH_JOINT_PREFIX = "hitch_"


def hitch_joint_names(trailers: int) -> tuple[str, ...]:
    """``("hitch_1", ..., "hitch_N")``: the joints of the hitch angles beta_i = theta_{i-1} - theta_i
    (car_common.trailer_geometry) a simulator towing ``trailers`` trailers publishes on joint_states."""
    return tuple(f"{HITCH_JOINT_PREFIX}{i}" for i in range(1, trailers + 1))

# --- frames (REP 105) --------------------------------------------------------------------------
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
