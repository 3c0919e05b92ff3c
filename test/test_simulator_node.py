"""The simulator node at topic level: the node in its own process, the test as a ROS client."""
import math
import subprocess
import sys

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from car_common.frames import quaternion_to_yaw
from car_common.ros.codecs import make_drive_cmd, time_to_ns
from car_common.types import DriveCommand
from car_sim.vehicle import Vehicle, VehicleConfig
from car_tools.processes import node_command

pytestmark = pytest.mark.ros
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


class OdomLog:
    def __init__(self, client, on_pose=None):
        self.poses: dict[int, tuple] = {}
        self.order: list[int] = []
        self.on_pose = on_pose
        client.node.create_subscription(Odometry, "odom", self.on_odom, RELIABLE)

    def on_odom(self, msg):
        p = msg.pose.pose
        stamp = time_to_ns(msg.header.stamp)
        if stamp not in self.poses:
            self.order.append(stamp)
        self.poses[stamp] = (p.position.x, p.position.y,
                             quaternion_to_yaw(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w))
        if self.on_pose is not None:
            self.on_pose(stamp, self.poses[stamp])


class Diagnostics:
    def __init__(self, client):
        self.last: dict[str, str] = {}
        client.node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diag, 10)

    def on_diag(self, msg):
        for status in msg.status:
            if status.name == "simulator":
                self.last = {kv.key: kv.value for kv in status.values}


def test_realtime_constant_steering_follows_the_circle(processes, ros_client):
    phi = 0.4
    radius = 1.0 / math.tan(phi)
    processes.start_node("simulator", ["-p", "wheelbase:=1.0", "-p", f"initial_state:=[0.0, 0.0, 0.0, {phi}]",
                                       "-p", "mode:=realtime", "-p", "control_period:=0.01"])
    log = OdomLog(ros_client)
    pub = ros_client.node.create_publisher(JointState, "drive_cmd", RELIABLE)
    ros_client.node.create_timer(0.02, lambda: pub.publish(make_drive_cmd(0, 1.0, 0.0)))
    assert ros_client.spin_until(lambda: any(p[0] > 1.0 for p in log.poses.values()), 30.0), \
        "the car did not drive 1 m along the circle"
    errors = [abs(math.hypot(x, y - radius) - radius) for x, y, _ in log.poses.values()]
    assert max(errors) < 1e-4
    assert len(log.poses) > 50


def _lockstep_run(processes, ros_client, name, steps=60, period=0.01):
    """Drive a lockstep simulator with a state-dependent law; returns the odometry by stamp."""
    processes.start_node("simulator", ["-p", "mode:=lockstep", "-p", f"control_period:={period}",
                                       "-p", "initial_state:=[0.0, 0.0, 0.1, 0.0]",
                                       "-p", f"duration:={steps * period}"], name=name)
    pub = ros_client.node.create_publisher(JointState, "drive_cmd", RELIABLE)
    answered: dict[int, object] = {}   # stamp -> the command sent for it

    def answer(stamp, pose):
        # A re-published state (the simulator's answer never arrived, e.g. sent before our writer
        # matched) gets the same command again, as the controller answers from its cache.
        if stamp not in answered:
            x, y, th = pose
            answered[stamp] = make_drive_cmd(stamp, 1.0 + 0.5 * math.sin(x), -0.8 * th + 0.3 * math.cos(stamp * 1e-9))
        pub.publish(answered[stamp])

    log = OdomLog(ros_client, answer)
    ok = ros_client.spin_until(lambda: len(answered) > steps, 60.0)
    processes.stop(name)
    assert ok, f"lockstep run answered {len(answered)} of {steps + 1} states"
    return {k: log.poses[k] for k in sorted(log.poses)}


def test_lockstep_is_deterministic_and_matches_the_pure_model(processes, ros_env):
    from ros_clients import RosClient
    runs = []
    for i in range(2):
        client = RosClient(f"client{i}")
        try:
            runs.append(_lockstep_run(processes, client, f"sim{i}"))
        finally:
            client.close()
    assert runs[0] == runs[1]  # identical numbers, bit for bit
    # The same law integrated headless with the pure model gives the same trajectory.
    vehicle = Vehicle(VehicleConfig(), (0.0, 0.0, 0.1, 0.0))
    for k, stamp in enumerate(sorted(runs[0])):
        x, y, th = runs[0][stamp]
        assert stamp == k * 10_000_000
        assert (x, y) == pytest.approx(vehicle.state[:2], abs=1e-12)
        assert math.remainder(th - vehicle.state[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        vehicle.step(DriveCommand(1.0 + 0.5 * math.sin(x), -0.8 * th + 0.3 * math.cos(stamp * 1e-9)), 0.01)


def test_watchdog_stops_the_car_when_commands_stop(processes, ros_client):
    processes.start_node("simulator", ["-p", "mode:=realtime", "-p", "control_period:=0.01",
                                       "-p", "cmd_timeout:=0.2"])
    log = OdomLog(ros_client)
    diag = Diagnostics(ros_client)
    pub = ros_client.node.create_publisher(JointState, "drive_cmd", RELIABLE)
    assert ros_client.spin_until(lambda: pub.get_subscription_count() > 0 and len(log.poses) > 5, 20.0)
    for _ in range(5):
        pub.publish(make_drive_cmd(0, 1.0, 0.0))
        ros_client.spin_for(0.02)
    assert ros_client.spin_until(lambda: any(p[0] > 0.05 for p in log.poses.values()), 10.0)
    # No more commands: after cmd_timeout of sim time the car stands still.
    # >= 1: a stall of this test process between its five commands may trip the watchdog early too.
    assert ros_client.spin_until(lambda: int(diag.last.get("watchdog_trips", "0")) >= 1, 10.0)
    ros_client.spin_for(0.3)
    last = log.order[-1]
    x_then = log.poses[last][0]
    ros_client.spin_for(0.5)
    assert log.order[-1] > last and log.poses[log.order[-1]][0] == x_then


def test_non_finite_and_malformed_commands_are_dropped_and_counted(processes, ros_client):
    processes.start_node("simulator", ["-p", "mode:=lockstep", "-p", "control_period:=0.01",
                                       "-p", "republish_period:=0.1"])
    log = OdomLog(ros_client)
    diag = Diagnostics(ros_client)
    pub = ros_client.node.create_publisher(JointState, "drive_cmd", RELIABLE)
    # Joining late: the lockstep simulator keeps re-publishing its first state.
    assert ros_client.spin_until(lambda: 0 in log.poses and pub.get_subscription_count() > 0, 20.0)
    pub.publish(make_drive_cmd(0, math.nan, 0.0))
    pub.publish(make_drive_cmd(0, 1.0, math.inf))
    bad = JointState(name=["drive"], velocity=[1.0])
    pub.publish(bad)
    assert ros_client.spin_until(lambda: diag.last.get("dropped_commands") == "3", 10.0), diag.last
    assert log.order == [0]  # nothing reached the wheels
    pub.publish(make_drive_cmd(0, 1.0, 0.0))
    assert ros_client.spin_until(lambda: 10_000_000 in log.poses, 10.0)
    assert all(math.isfinite(v) for p in log.poses.values() for v in p)
    assert log.poses[10_000_000][0] == pytest.approx(0.01, abs=1e-12)


@pytest.mark.parametrize("args,name", [
    (["-p", "wheelbase:=-1.0"], "wheelbase"),
    (["-p", "mode:=fast"], "mode"),
    (["-p", "initial_state:=[0.0, 1.0]"], "initial_state"),
    (["-p", "control_period:=0.0"], "control_period"),
    (["-p", "model:=tank"], "model"),
    (["-p", "max_speed:=0.0"], "max_speed"),
    (["-p", "max_steering_rate:=1e9"], "max_steering_rate"),
    (["-p", "max_steering_angle:=1.6"], "max_steering_angle"),
    (["-p", "workspace:=-1.0"], "workspace"),
    (["-p", "initial_state:=[1e300, 0.0, 0.0, 0.0]"], "initial_state"),
    (["-p", "workspace:=10.0", "-p", "initial_state:=[0.0, 10.5, 0.0, 0.0]"], "initial_state"),
])
def test_invalid_parameters_are_refused_naming_the_parameter(ros_env, args, name):
    proc = subprocess.run(node_command("simulator", args), env=ros_env, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert f"'{name}'" in proc.stderr and "must be" in proc.stderr


def test_help_lists_parameters():
    proc = subprocess.run([sys.executable, "-m", "car_sim.nodes.simulator_node", "--help"], capture_output=True,
                          text=True, timeout=30)
    assert proc.returncode == 0 and "wheelbase" in proc.stdout and "cmd_timeout" in proc.stdout


def test_cmd_vel_yaw_rate_becomes_a_steering_set_point(processes, ros_client):
    """cmd_vel is geometry_msgs/Twist by default (Nav2 on Jazzy, teleop_twist_keyboard)."""
    from geometry_msgs.msg import Twist

    processes.start_node("simulator", ["-p", "mode:=realtime", "-p", "control_period:=0.01", "-p", "wheelbase:=1.0"])
    yaw_rates = []

    def on_odom(msg):
        yaw_rates.append(msg.twist.twist.angular.z)

    ros_client.node.create_subscription(Odometry, "odom", on_odom, RELIABLE)
    pub = ros_client.node.create_publisher(Twist, "cmd_vel", 10)

    def send():
        m = Twist()
        m.linear.x, m.angular.z = 1.0, 0.5
        pub.publish(m)

    ros_client.node.create_timer(0.02, send)
    assert ros_client.spin_until(lambda: len(yaw_rates) > 20 and abs(yaw_rates[-1] - 0.5) < 1e-9, 30.0), yaw_rates[-5:]


@pytest.mark.slow
def test_commands_and_poses_beyond_the_bounds_are_dropped_by_reason(processes, ros_client):
    """Finding 2: drive_cmd velocity [1e300, 0] moved the car to x = 2e300 m and initialpose
    x = 1e300 was accepted; now each is dropped, counted as dropped_<reason>, never integrated."""
    from geometry_msgs.msg import PoseWithCovarianceStamped, TwistStamped

    processes.start_node("simulator", ["-p", "mode:=lockstep", "-p", "control_period:=0.01",
                                       "-p", "republish_period:=0.1", "-p", "max_steering_rate:=20.0",
                                       "-p", "cmd_vel_stamped:=true"])
    log = OdomLog(ros_client)
    diag = Diagnostics(ros_client)
    drive = ros_client.node.create_publisher(JointState, "drive_cmd", RELIABLE)
    twist = ros_client.node.create_publisher(TwistStamped, "cmd_vel", RELIABLE)
    pose = ros_client.node.create_publisher(PoseWithCovarianceStamped, "initialpose", RELIABLE)
    assert ros_client.spin_until(lambda: 0 in log.poses and all(
        p.get_subscription_count() > 0 for p in (drive, twist, pose)), 20.0)
    for v1, v2, angle in ((1e300, 0.0, None), (-50.5, 0.0, None), (1.0, 1e300, None), (1.0, -20.5, None),
                          (1.0, 0.0, 1.5708)):
        drive.publish(make_drive_cmd(0, v1, v2, angle))
    for v1, yaw_rate in ((1e300, 0.0), (1.0, 1e300)):   # the speed, and a steering angle of pi/2
        m = TwistStamped()
        m.twist.linear.x, m.twist.angular.z = v1, yaw_rate
        twist.publish(m)
    far = PoseWithCovarianceStamped()
    far.pose.pose.position.x, far.pose.pose.orientation.w = 1e300, 1.0
    pose.publish(far)
    expected = {"dropped_speed_bound": "3", "dropped_steering_rate_bound": "2", "dropped_steering_angle_bound": "2",
                "dropped_initialpose_workspace_bound": "1"}
    assert ros_client.spin_until(lambda: all(diag.last.get(k) == v for k, v in expected.items()), 10.0), diag.last
    assert diag.last["dropped_commands"] == "8" and diag.last["accepted_commands"] == "0"
    assert diag.last["last_drop"].split(" at ")[0] in {k[len("dropped_"):] for k in expected}
    assert log.order == [0] and log.poses[0] == (0.0, 0.0, 0.0)   # nothing reached the wheels
    drive.publish(make_drive_cmd(0, 50.0, -20.0))                   # at the bounds: accepted
    assert ros_client.spin_until(lambda: 10_000_000 in log.poses, 10.0)
    assert log.poses[10_000_000][0] == pytest.approx(0.5, abs=1e-3)


# -- realtime at every period and rate (issue 9, finding 1) ---------------------------------------
REALTIME_RATES = [
    pytest.param(0.001, 1.0, id="1kHz-default-period"),
    pytest.param(0.0002, 1.0, id="5kHz-short-period"),
    pytest.param(0.01, 20.0, id="100Hz-x20"),
    pytest.param(0.001, 100.0, id="1kHz-x100"),
    pytest.param(1.0, 1.0, id="1Hz-long-period", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("period,rate", REALTIME_RATES)
def test_realtime_reads_commands_poses_and_publishes_diagnostics_at_every_period(processes, ros_client,
                                                                                  period, rate):
    from geometry_msgs.msg import PoseWithCovarianceStamped

    processes.start_node("simulator", ["-p", "mode:=realtime", "-p", f"control_period:={period}",
                                       "-p", f"real_time_factor:={rate}", "-p", "cmd_timeout:=2.0"])
    log = OdomLog(ros_client)
    diag = Diagnostics(ros_client)
    pub = ros_client.node.create_publisher(JointState, "drive_cmd", RELIABLE)
    ros_client.node.create_timer(0.02, lambda: pub.publish(make_drive_cmd(0, 1.0, 0.0)))
    assert ros_client.spin_until(lambda: any(p[0] > 0.0 for p in log.poses.values()), 30.0), \
        "drive_cmd was never applied: the car did not move"
    assert ros_client.spin_until(lambda: int(diag.last.get("accepted_commands", "0")) > 0, 30.0), \
        f"no /diagnostics counting accepted commands: {diag.last}"
    pose_pub = ros_client.node.create_publisher(PoseWithCovarianceStamped, "initialpose", 10)
    pose = PoseWithCovarianceStamped()
    pose.pose.pose.position.x, pose.pose.pose.orientation.w = 50.0, 1.0
    ros_client.node.create_timer(0.1, lambda: pose_pub.publish(pose))
    assert ros_client.spin_until(lambda: any(p[0] >= 50.0 for p in log.poses.values()), 30.0), \
        "initialpose was never applied"


def test_realtime_1khz_cmd_vel_becomes_a_steering_set_point(processes, ros_client):
    """TwistStamped with cmd_vel_stamped:=true."""
    from geometry_msgs.msg import TwistStamped

    processes.start_node("simulator", ["-p", "mode:=realtime", "-p", "wheelbase:=1.0",
                                       "-p", "cmd_vel_stamped:=true"])  # period 1 ms
    yaw_rates = []
    ros_client.node.create_subscription(Odometry, "odom", lambda m: yaw_rates.append(m.twist.twist.angular.z),
                                        RELIABLE)
    pub = ros_client.node.create_publisher(TwistStamped, "cmd_vel", 10)
    msg = TwistStamped()
    msg.twist.linear.x, msg.twist.angular.z = 1.0, 0.5
    ros_client.node.create_timer(0.02, lambda: pub.publish(msg))
    assert ros_client.spin_until(lambda: len(yaw_rates) > 20 and abs(yaw_rates[-1] - 0.5) < 1e-9, 30.0), \
        yaw_rates[-5:]


def test_sigint_stops_a_1khz_realtime_simulator_cleanly(processes, ros_client, tmp_path):
    """Finding 9: SIGINT printed 'simulator: error: Failed to publish: publisher's context is invalid'."""
    processes.start_node("simulator", ["-p", "mode:=realtime", "-p", "control_period:=0.001"])
    log = OdomLog(ros_client)
    assert ros_client.spin_until(lambda: len(log.poses) > 200, 30.0)
    code = processes.stop("simulator")
    text = (tmp_path / "logs" / "simulator.log").read_text(errors="replace")
    assert code == 0, text
    assert "error" not in text.lower(), text
    assert "stopped at t=" in text and "realtime:" in text  # says where it stopped, with its statistics


def test_realtime_1khz_serves_parameter_services(processes, ros_client):
    from rcl_interfaces.srv import GetParameters

    processes.start_node("simulator", ["-p", "mode:=realtime"])  # period 1 ms
    client = ros_client.node.create_client(GetParameters, "/simulator/get_parameters")
    assert ros_client.spin_until(client.service_is_ready, 30.0)
    future = client.call_async(GetParameters.Request(names=["control_period", "mode"]))
    assert ros_client.spin_until(future.done, 30.0), "the parameter service never answered"
    values = future.result().values
    assert values[0].double_value == 0.001 and values[1].string_value == "realtime"
