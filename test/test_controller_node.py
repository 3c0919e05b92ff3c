"""The controller node at topic level: a separate process, this test as an ordinary rclpy client.

Most checks use two tiny strategies written into a temporary module and registered in the node's
process (``registry.register``), so the checks do not depend on the chapter's laws: ``test_counter``
answers ``v1 = number of calls so far`` (a repeated call would show), ``test_goal`` steers towards
a goal. One test runs the real ``approximate_linearization`` against the headless computation.
"""
from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path as FsPath

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from car_common.frames import through_quaternion
from car_common.ros.codecs import make_joint_states, make_odom, parse_drive_cmd, time_to_ns
from car_common.types import Measurement
from car_control.nodes.controller_node import LATCHED, STATE_QOS
from car_control.nodes.controller_params import controller_arguments, gain_default
from car_control.nodes.reference_wire import goal_to_msg, trajectory_to_msg
from car_control.reference.kinds import build_reference
from car_control.reference.types import Goal
from car_control.strategies import BUILTIN_STRATEGIES, make_strategy, strategy_class
from car_tools.processes import ProcessGroup, ros_environment, wait_until

START_TIMEOUT = 30.0
ANSWER_TIMEOUT = 15.0
ROOT = FsPath(__file__).resolve().parent.parent

FAKE_COUNTER = '''
from dataclasses import dataclass
from car_control.reference.kinds import ReferenceKind
from car_control.strategies.base import Strategy, StrategyOutput, gain

@dataclass(frozen=True)
class Gains:
    scale: float = gain(1.0, "scale of v1", minimum=0.0, exclusive_minimum=True)

class Counter(Strategy):
    name = "test_counter"
    Gains = Gains
    _reference_kind = ReferenceKind.TRAJECTORY
    def reset(self):
        self.calls = 0
    def command(self, t, state, reference):
        self.calls += 1
        sample = reference.sample(t)
        return StrategyOutput(self.gains.scale * self.calls, t, {"calls": float(self.calls), "x_d": sample.x})

STRATEGY = Counter
'''

FAKE_GOAL = '''
from dataclasses import dataclass
from car_control.reference.kinds import ReferenceKind
from car_control.strategies.base import Strategy, StrategyOutput, gain

@dataclass(frozen=True)
class Gains:
    k: float = gain(2.0, "proportional gain", minimum=0.0, exclusive_minimum=True)

class ToGoal(Strategy):
    name = "test_goal"
    Gains = Gains
    _reference_kind = ReferenceKind.GOAL
    def command(self, t, state, goal):
        return StrategyOutput(self.gains.k * (goal.x - state[0]), goal.theta, {"k": self.gains.k})

STRATEGY = ToGoal
'''

FAKE_BAD = '''
from car_control.reference.kinds import ReferenceKind
from car_control.strategies.base import Strategy, StrategyOutput

class Bad(Strategy):
    name = "test_bad"
    _reference_kind = ReferenceKind.GOAL
    def command(self, t, state, goal):
        if state[0] > 10.0:
            raise RuntimeError("law exploded")
        return StrategyOutput(float("nan"), 1.0)

STRATEGY = Bad
'''

LAUNCH = ("import sys; sys.path.insert(0, {path!r}); from car_control.strategies import register; "
          "register('test_counter', 'fake_counter_strategy'); register('test_goal', 'fake_goal_strategy'); "
          "register('test_bad', 'fake_bad_strategy'); "
          "from car_control.nodes.controller_node import main; sys.exit(main(sys.argv))")


# --------------------------------------------------------------------------- helpers
def spin_until(node, predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        rclpy.spin_once(node, timeout_sec=0.02)
    return bool(predicate())


def call(node, srv_type, service: str, request, timeout: float = 20.0):
    cli = node.create_client(srv_type, service)
    try:
        assert spin_until(node, cli.service_is_ready, timeout), f"{service} not available"
        future = cli.call_async(request)
        assert spin_until(node, future.done, timeout), f"{service} timed out"
        return future.result()
    finally:
        node.destroy_client(cli)


def set_parameter(node, name: str, value):
    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return call(node, SetParameters, "/controller/set_parameters", req).results[0]


def get_parameters(node, names):
    res = call(node, GetParameters, "/controller/get_parameters", GetParameters.Request(names=list(names)))
    return {n: parameter_value_to_python(v) for n, v in zip(names, res.values)}


class Rig:
    """This test's side of the wire: publishes states and references, collects commands and diagnostics."""

    def __init__(self, node):
        self.node = node
        self.odom_pub = node.create_publisher(Odometry, "odom", STATE_QOS)
        self.js_pub = node.create_publisher(JointState, "joint_states", STATE_QOS)
        self.traj_pub = node.create_publisher(MultiDOFJointTrajectory, "reference_trajectory", LATCHED)
        self.goal_pub = node.create_publisher(PoseStamped, "goal_pose", LATCHED)
        self.commands: list[JointState] = []
        self.diagnostics: list[dict[str, str]] = []
        self.subs = [node.create_subscription(JointState, "drive_cmd", self.commands.append, STATE_QOS),
                     node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)]

    def close(self) -> None:
        for pub in (self.odom_pub, self.js_pub, self.traj_pub, self.goal_pub):
            self.node.destroy_publisher(pub)
        for sub in self.subs:
            self.node.destroy_subscription(sub)

    def _on_diag(self, msg):
        for s in msg.status:
            if s.name == "controller":
                self.diagnostics.append({"message": s.message, "level": int.from_bytes(s.level, "little")
                                         if isinstance(s.level, bytes) else int(s.level),
                                         **{kv.key: kv.value for kv in s.values}})

    def wait_connected(self, timeout: float = START_TIMEOUT) -> None:
        ok = spin_until(self.node, lambda: self.odom_pub.get_subscription_count() >= 1
                        and self.js_pub.get_subscription_count() >= 1
                        and self.node.count_publishers("drive_cmd") >= 1 and self.diagnostics, timeout)
        assert ok, "controller did not come up"

    def send_state(self, stamp_ns: int, x=0.0, y=0.0, theta=0.0, phi=0.0, joint_first=False):
        m = Measurement(x, y, theta, phi, 0.0, 0.0, 0.0, 0.0)
        odom, js = make_odom(stamp_ns, m), make_joint_states(stamp_ns, m, 1.0)
        for pub, msg in ((self.js_pub, js), (self.odom_pub, odom)) if joint_first else \
                ((self.odom_pub, odom), (self.js_pub, js)):
            pub.publish(msg)

    def answers(self, stamp_ns: int) -> list[JointState]:
        return [c for c in self.commands if time_to_ns(c.header.stamp) == stamp_ns]

    def wait_answer(self, stamp_ns: int, count: int = 1, timeout: float = ANSWER_TIMEOUT) -> JointState:
        assert spin_until(self.node, lambda: len(self.answers(stamp_ns)) >= count, timeout), \
            f"no command answering the state at {stamp_ns} ns"
        return self.answers(stamp_ns)[-1]

    def wait_diag(self, predicate, timeout: float = ANSWER_TIMEOUT) -> dict[str, str]:
        start = len(self.diagnostics)
        assert spin_until(self.node, lambda: any(predicate(d) for d in self.diagnostics[start:]), timeout), \
            f"diagnostics never matched; last: {self.diagnostics[-1] if self.diagnostics else None}"
        return next(d for d in self.diagnostics[start:] if predicate(d))


def command_values(cmd: JointState) -> tuple[float, float]:
    parsed, reason = parse_drive_cmd(cmd)
    assert parsed is not None, reason
    assert all(math.isfinite(v) for v in cmd.velocity)
    return parsed.drive_velocity, parsed.steering_rate


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def client(ros_domain_id):
    rclpy.init()
    node = rclpy.create_node("controller_test_client")
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


@pytest.fixture(scope="class")
def rig(client):
    r = Rig(client)
    try:
        yield r
    finally:
        r.close()  # its latched references must not reach the controllers of later tests


@pytest.fixture(scope="class")
def fake_controller(ros_domain_id, tmp_path_factory, rig):
    """One controller process (strategy test_counter) shared by the tests of the class, in order."""
    modules = tmp_path_factory.mktemp("fake_strategies")
    (modules / "fake_counter_strategy.py").write_text(FAKE_COUNTER)
    (modules / "fake_goal_strategy.py").write_text(FAKE_GOAL)
    (modules / "fake_bad_strategy.py").write_text(FAKE_BAD)
    group = ProcessGroup(ros_environment(ros_domain_id), log_dir=modules / "logs")
    with group:
        group.start("controller", [sys.executable, "-c", LAUNCH.format(path=str(modules)), "--ros-args",
                                   "-p", "strategy:=test_counter", "-p", "reference_timeout:=0.5"])
        rig.wait_connected()
        yield group
        group.check_alive()


# --------------------------------------------------------------------------- tests (shared process)
class TestSharedController:
    """Checks run in order against one controller process."""

    def test_missing_reference_gives_zero_command_and_diagnostic(self, rig, fake_controller):
        rig.send_state(100_000_000)
        cmd = rig.wait_answer(100_000_000)  # held for reference_timeout (0.5 s), then answered
        assert command_values(cmd) == (0.0, 0.0)
        d = rig.wait_diag(lambda d: d["reference"].startswith("missing reference_trajectory"))
        assert int(d["zero_no_reference"]) >= 1 and d["strategy"] == "test_counter"


    def test_one_command_per_state_and_duplicate_gets_cached_command(self, rig, fake_controller):
        trajectory = build_reference("trajectory", "line", {"speed": 1.0}, 0.0, "forward", wheelbase=1.0,
                                     sample_period=0.01, duration=3.0)
        rig.traj_pub.publish(trajectory_to_msg(trajectory))
        rig.wait_diag(lambda d: d["reference"] == "ok")
        stamps = [1_000_000_000, 1_001_000_000, 1_002_000_000]
        values = []
        for i, stamp in enumerate(stamps):
            rig.send_state(stamp, x=0.1 * i, joint_first=bool(i % 2))   # pairing works in either order
            values.append(command_values(rig.wait_answer(stamp)))
        assert [v[0] for v in values] == [1.0, 2.0, 3.0]                 # one strategy call per state
        assert [v[1] for v in values] == [s * 1e-9 for s in stamps]      # t = stamp_ns * 1e-9
        # The simulator re-publishes the state it waits on: the same command, the strategy not called.
        rig.send_state(stamps[-1], x=0.2)
        again = rig.wait_answer(stamps[-1], count=2)
        assert command_values(again) == values[-1]
        rig.send_state(1_003_000_000)
        assert command_values(rig.wait_answer(1_003_000_000))[0] == 4.0  # not 5: no call for the duplicate
        assert all(len(rig.answers(s)) == 1 for s in stamps[:-1])
        d = rig.wait_diag(lambda d: int(d["resent"]) >= 1 and int(d["strategy_calls"]) >= 4)
        assert d["diag.calls"] == "4"


    def test_stale_trajectory_gives_zero_command(self, rig, fake_controller):
        # The trajectory ends at 3 s; reference_timeout is 0.5 s.
        rig.send_state(3_600_000_000)
        assert command_values(rig.wait_answer(3_600_000_000)) == (0.0, 0.0)
        rig.wait_diag(lambda d: int(d.get("zero_reference_stale", "0")) >= 1)


    def test_malformed_states_are_dropped_counted_and_never_give_nan(self, rig, fake_controller):
        nan = float("nan")
        rig.send_state(4_000_000_000, x=nan)
        rig.send_state(4_001_000_000, phi=nan)
        m = Measurement(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        odom = make_odom(4_002_000_000, m)
        odom.pose.pose.orientation.w = 0.0   # zero quaternion
        rig.odom_pub.publish(odom)
        rig.js_pub.publish(make_joint_states(4_002_000_000, m, 1.0))
        for stamp in (4_000_000_000, 4_001_000_000, 4_002_000_000):
            assert command_values(rig.wait_answer(stamp)) == (0.0, 0.0)
        d = rig.wait_diag(lambda d: int(d.get("dropped_state", "0")) >= 3)
        assert "zero quaternion" in d["last_drop_reason"]
        # A malformed reference is dropped and counted; the previous one stays in use.
        bad = trajectory_to_msg(build_reference("trajectory", "line", {}, 0.0, "forward", wheelbase=1.0,
                                                sample_period=0.1, duration=1.0))
        bad.points[3].velocities[0].linear.x = nan
        rig.traj_pub.publish(bad)
        d = rig.wait_diag(lambda d: int(d.get("dropped_trajectory", "0")) >= 1)
        assert "non-finite" in d["last_drop_reason"]
        assert all(all(math.isfinite(v) for v in c.velocity) for c in rig.commands)


    def test_strategy_switch_at_run_time_and_refusals(self, rig, fake_controller, client):
        rig.goal_pub.publish(goal_to_msg(Goal(2.0, 0.0, 0.25)))
        result = set_parameter(client, "strategy", "nope")
        assert not result.successful
        assert ("unknown strategy 'nope'" in result.reason and "test_counter" in result.reason
                and "test_goal" in result.reason)
        result = set_parameter(client, "test_goal.k", -1.0)
        assert not result.successful and "test_goal.k" in result.reason and "> 0" in result.reason, result.reason
        result = set_parameter(client, "mode", "realtime")
        assert not result.successful and "mode" in result.reason
        result = set_parameter(client, "strategy", "test_goal")
        assert result.successful, result.reason
        d = rig.wait_diag(lambda d: d["strategy"] == "test_goal")
        assert "test_counter -> test_goal" in d["last_switch"]
        rig.send_state(5_000_000_000, x=0.5)
        assert command_values(rig.wait_answer(5_000_000_000)) == (2.0 * 1.5, 0.25)
        # A gain of the active strategy (an int is accepted for a float gain) rebuilds it.
        result = set_parameter(client, "test_goal.k", 3)
        assert result.successful, result.reason
        rig.send_state(5_001_000_000, x=0.5)
        assert command_values(rig.wait_answer(5_001_000_000)) == (3.0 * 1.5, 0.25)
        # Back to the counter: a clean state, so its count starts again at 1.
        assert set_parameter(client, "strategy", "test_counter").successful
        rig.send_state(2_000_000_000)   # an earlier stamp: a new run for the strategy
        assert command_values(rig.wait_answer(2_000_000_000))[0] == 1.0

    def test_failing_law_gives_zero_command_and_the_node_survives(self, rig, fake_controller, client):
        assert set_parameter(client, "strategy", "test_bad").successful
        rig.send_state(6_000_000_000)               # the law returns NaN
        assert command_values(rig.wait_answer(6_000_000_000)) == (0.0, 0.0)
        rig.send_state(6_001_000_000, x=11.0)       # the law raises
        assert command_values(rig.wait_answer(6_001_000_000)) == (0.0, 0.0)
        d = rig.wait_diag(lambda d: d["strategy_errors"] == "1" and int(d.get("guard_non_finite_command", "0")) >= 1)
        assert "law exploded" in d["last_error"]
        assert all(all(math.isfinite(v) for v in c.velocity) for c in rig.commands)


# --------------------------------------------------------------------------- tests (own processes)
@pytest.mark.parametrize("strategy,kind,curve,params,gains", [
    ("approximate_linearization", "trajectory", "sinusoid", {}, {"lambda1": 4.0}),
    ("input_scaling_path_following", "path", "circle", {"radius": 2.0}, {}),
    ("smooth_time_varying", "goal", "", {}, {"k_u1": 5.0}),
])
def test_real_strategy_matches_headless_through_the_planner(client, processes, strategy, kind, curve, params, gains):
    """planner -> controller with a chapter law: the commands equal the headless ones (1e-9)."""
    from car_control.nodes.planner_node import planner_arguments

    rig = Rig(client)
    try:
        goal = (0.5, 0.0, 0.1)
        processes.start_node("planner", planner_arguments(kind, curve, params, 0.0, 2.0, 0.001, goal=goal,
                                                          use_sim_time=False))
        processes.start_node("controller", controller_arguments(strategy, gains, wheelbase=1.0, use_sim_time=False))
        rig.wait_connected()
        rig.wait_diag(lambda d: d["strategy"] == strategy and d["reference"] == "ok", START_TIMEOUT)
        reference = build_reference(kind, curve, params, 0.0, "forward", goal, wheelbase=1.0,
                                    sample_period=0.001, duration=2.0)
        headless = make_strategy(strategy, 1.0, gains)
        moved = 0
        for k in range(5):
            stamp = 10_000_000 + k * 1_000_000
            state = (-0.1 + 0.001 * k, 0.05, 0.2, 0.01)
            rig.send_state(stamp, *state)
            ros = command_values(rig.wait_answer(stamp))
            seen = (state[0], state[1], through_quaternion(state[2]), state[3])
            out = headless.safe_command(stamp * 1e-9, seen, reference)
            assert abs(ros[0] - out.drive_velocity) <= 1e-9 and abs(ros[1] - out.steering_rate) <= 1e-9, (k, ros, out)
            moved += abs(ros[0]) > 1e-3
        assert moved == 5  # real commands, not the zero command of a missing reference
        processes.check_alive()
    finally:
        rig.close()


def test_every_strategy_params_file_loads(client, processes):
    files = sorted((ROOT / "config" / "strategies").glob("*.yaml"))
    assert [f.stem for f in files] == list(BUILTIN_STRATEGIES)
    args = []
    for f in files:
        args += ["--params-file", str(f)]
    # The last file names a law of a car towing trailers (trailer_* sort last): give it one.
    processes.start_node("controller", args + ["-p", "trailers:=[1.0]"])
    names = ["strategy"] + [f"{n}.{f.name}" for n in BUILTIN_STRATEGIES
                            for f in dataclasses.fields(strategy_class(n).Gains)]
    values = get_parameters(client, names)
    assert values["strategy"] == files[-1].stem   # the last file's strategy wins; every gain loaded
    for n in BUILTIN_STRATEGIES:
        for f in dataclasses.fields(strategy_class(n).Gains):
            expected = gain_default(f)
            got = values[f"{n}.{f.name}"]
            assert (list(got) if isinstance(expected, list) else got) == expected, (n, f.name)
    processes.check_alive()


def test_bad_strategy_at_start_up_exits_with_known_names(processes, tmp_path):
    proc = processes.start_node("controller", ["-p", "strategy:=nope"], name="bad_controller")
    assert wait_until(lambda: proc.poll() is not None, START_TIMEOUT)
    assert proc.returncode == 2
    proc = processes.start_node("controller", ["-p", "strategy:=approximate_linearization",
                                               "-p", "approximate_linearization.lambda1:=-3.0"], name="bad_gain")
    assert wait_until(lambda: proc.poll() is not None, START_TIMEOUT)
    assert proc.returncode == 2
    processes.stop_all()
    log = (tmp_path / "logs" / "bad_controller.log").read_text()
    assert "unknown strategy 'nope'" in log and "approximate_linearization" in log
    log = (tmp_path / "logs" / "bad_gain.log").read_text()
    assert "approximate_linearization.lambda1" in log and "> 0" in log


DFL_GAINS = {"form": "car", "k_a": 15.0, "k_v": 75.0, "k_p": 125.0, "xi_init": "reference", "xi1_threshold": 0.05}


@pytest.mark.slow
def test_input_guard_states_references_initialpose_and_saturation(client, processes):
    """Finding 2: one odom at x = 1e300 made dynamic_feedback_linearization answer v2 = 1.2e302 and
    poisoned its compensator. Now: refused, zero command, the law reset (the next answer is a fresh
    law's); references outside the workspace dropped; initialpose resets the law; commands beyond
    the bounds saturated exactly as the headless runner does, and reported."""
    from geometry_msgs.msg import PoseWithCovarianceStamped

    from car_common.bounds import Bounds

    rig = Rig(client)
    pose_pub = client.create_publisher(PoseWithCovarianceStamped, "initialpose", 10)
    bounds = Bounds(max_speed=0.3)
    try:
        processes.start_node("controller", controller_arguments("dynamic_feedback_linearization", DFL_GAINS,
                                                                wheelbase=0.1, use_sim_time=False)
                             + ["-p", "max_speed:=0.3"])
        rig.wait_connected()
        reference = build_reference("trajectory", "eight", {"size": 1.0, "angular_frequency": 0.5}, 0.0, "forward",
                                    wheelbase=0.1, sample_period=0.001, duration=3.0)
        rig.traj_pub.publish(trajectory_to_msg(reference))
        rig.wait_diag(lambda d: d["reference"] == "ok", START_TIMEOUT)
        headless = make_strategy("dynamic_feedback_linearization", 0.1, DFL_GAINS)

        def step(k: int, state, law=None) -> tuple[tuple[float, float], tuple[float, float]]:
            stamp = k * 1_000_000
            rig.send_state(stamp, *state)
            ros = command_values(rig.wait_answer(stamp))
            seen = (state[0], state[1], through_quaternion(state[2]), state[3])
            out = (law or headless).safe_command(stamp * 1e-9, seen, reference, bounds)
            return ros, (out.drive_velocity, out.steering_rate)

        for k in range(1, 4):
            ros, expected = step(k, (-0.2 + 0.001 * k, -0.2, 0.0, 0.0))
            assert ros == expected
        assert ros[0] == 0.3   # saturated at max_speed
        d = rig.wait_diag(lambda d: int(d.get("saturated_speed_bound", "0")) >= 3)
        assert int(d["saturated_commands"]) >= 3 and "speed_bound" in d["last_saturation"]

        rig.send_state(4_000_000, x=1e300)   # beyond the workspace: refused, zero command
        assert command_values(rig.wait_answer(4_000_000)) == (0.0, 0.0)
        d = rig.wait_diag(lambda d: d.get("dropped_state_workspace_bound") == "1")
        assert d["zero_refused_state"] == "1" and "workspace_bound" in d["last_drop_reason"]
        ros, fresh = step(5, (-0.19, -0.2, 0.0, 0.0), make_strategy("dynamic_feedback_linearization", 0.1, DFL_GAINS))
        assert ros == fresh                  # the law starts afresh: not poisoned
        headless = make_strategy("dynamic_feedback_linearization", 0.1, DFL_GAINS)
        headless.safe_command(5e-3, (-0.19, -0.2, through_quaternion(0.0), 0.0), reference, bounds)

        far = trajectory_to_msg(reference)
        far.points[7].transforms[0].translation.x = 2000.0
        rig.traj_pub.publish(far)            # outside the workspace: dropped, the previous one kept
        d = rig.wait_diag(lambda d: d.get("dropped_trajectory_workspace_bound") == "1")
        assert "outside the workspace" in d["last_drop_reason"]
        ros, expected = step(6, (-0.18, -0.2, 0.0, 0.01))
        assert ros == expected

        # A reference_spec leaving the workspace, and one whose curve cannot be evaluated (review of
        # issue 9: it raised in the callback and the controller exited): dropped, the node lives on.
        from std_msgs.msg import String

        from car_common.contract import REFERENCE_SPEC as SPEC_TOPIC
        from car_control.reference.spec import trajectory_spec
        spec_pub = client.create_publisher(String, SPEC_TOPIC, LATCHED)
        import json

        lazy = build_reference("trajectory", "line", {"speed": 100.0}, 0.0, "forward", wheelbase=0.1,
                               sample_period=0.001, duration=100.0)
        far_spec = trajectory_spec("line", {"speed": 100.0}, 0.0, "forward", 100.0, 0.001, 0.1, lazy,
                                   lazy.window(0, 10))
        broken = dict(json.loads(far_spec), curve="circle", params={"radius": 1e308, "angular_velocity": 1e308})
        for text, count in ((far_spec, 1), (json.dumps(broken), 2)):
            spec_pub.publish(String(data=text))
            rig.wait_diag(lambda d: int(d.get("dropped_trajectory_workspace_bound", "0"))
                          + int(d.get("dropped_reference_spec", "0")) >= count + 1)
        ros, expected = step(8, (-0.17, -0.2, 0.0, 0.01))
        assert ros == expected               # still the table received before
        client.destroy_publisher(spec_pub)

        pose = PoseWithCovarianceStamped()
        pose.pose.pose.position.x, pose.pose.pose.orientation.w = 1e300, 1.0
        pose_pub.publish(pose)               # refused, as the simulator refuses it
        rig.wait_diag(lambda d: d.get("dropped_initialpose_workspace_bound") == "1")
        pose.pose.pose.position.x = 0.4
        pose_pub.publish(pose)               # the car was teleported: the law starts afresh
        rig.wait_diag(lambda d: d.get("initialpose_resets") == "1")
        ros, fresh = step(9, (0.4, 0.0, 0.0, 0.0), make_strategy("dynamic_feedback_linearization", 0.1, DFL_GAINS))
        assert ros == fresh
        assert all(abs(v1) <= 0.3 and abs(v2) <= 100.0 for v1, v2 in map(command_values, rig.commands))
        processes.check_alive()
    finally:
        client.destroy_publisher(pose_pub)
        rig.close()


@pytest.mark.parametrize("arg,words", [
    ("max_speed:=0.0", ["max_speed", "(0, 1e3] m/s"]),
    ("max_steering_rate:=-1.0", ["max_steering_rate", "(0, 1e4] rad/s"]),
    ("max_steering_angle:=2.0", ["max_steering_angle", "(0, pi/2) rad"]),
    ("workspace:=1e300", ["workspace", "(0, 1e7] m"]),
])
def test_bad_bound_at_start_up_exits_naming_it(processes, tmp_path, arg, words):
    proc = processes.start_node("controller", ["-p", arg], name="bad_bound")
    assert wait_until(lambda: proc.poll() is not None, START_TIMEOUT)
    assert proc.returncode == 2
    processes.stop_all()
    log = (tmp_path / "logs" / "bad_bound.log").read_text()
    assert all(w in log for w in words), log
