"""The controller's faults in lockstep (issue 9, item 6), every node in its own process.

- killed and restarted: the new controller takes over (the run goes on to its end) with no command
  beyond the bounds (before: catch-up commands with v2 up to 924 rad/s);
- joining late on a time-indexed reference: it answers its first state with the law at the
  CURRENT sim time, exactly as a fresh headless law does there, its commands saturated at the
  bounds (the defined behaviour, see the controller's docstring "Late join and restart");
- initialpose: the simulator teleports the car and the controller resets its strategy.

Wall times (take-over after the first state) are printed, never asserted.
"""
from __future__ import annotations

import math
import re
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from car_common.bounds import DEFAULT_BOUNDS
from car_common.frames import quaternion_to_yaw, through_quaternion
from car_common.ros.codecs import make_drive_cmd, parse_drive_cmd, time_to_ns
from car_common.ros.qos import STREAM_QOS
from car_common.types import DriveCommand
from car_control.reference.kinds import build_reference_from_spec
from car_control.strategies import make_strategy
from car_sim.vehicle import Vehicle
from car_tools.ros_run import controller_args, planner_args, simulator_args
from car_tools.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
TIMEOUT = 120.0   # only stops a hung test (a loaded machine discovers slowly)


class Loop:
    """The test's view of the loop: /clock, odom, drive_cmd (with wall arrival times), diagnostics."""

    def __init__(self, client, odom: bool = True, commands: bool = True):
        self.client = client
        node = client.node
        self.clock_ns = -1
        self.clock_walls: list[tuple[float, int]] = []
        self.poses: dict[int, tuple[float, float, float]] = {}
        self.commands: list[tuple[float, int, float, float]] = []   # (wall, stamp, v1, v2)
        self.diag: dict[str, dict[str, str]] = {}
        node.create_subscription(Clock, "/clock", self._on_clock, STREAM_QOS)
        if odom:
            node.create_subscription(Odometry, "odom", self._on_odom, STREAM_QOS)
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)
        if commands:
            self.listen_commands()

    def listen_commands(self):
        return self.client.node.create_subscription(JointState, "drive_cmd", self._on_cmd, STREAM_QOS)

    def _on_clock(self, msg):
        self.clock_ns = max(self.clock_ns, time_to_ns(msg.clock))
        self.clock_walls.append((time.time(), time_to_ns(msg.clock)))

    def _on_odom(self, msg):
        p = msg.pose.pose
        q = p.orientation
        self.poses[time_to_ns(msg.header.stamp)] = (p.position.x, p.position.y,
                                                     quaternion_to_yaw(q.x, q.y, q.z, q.w))

    def _on_cmd(self, msg):
        cmd, _ = parse_drive_cmd(msg)
        v = (math.nan, math.nan) if cmd is None else (cmd.drive_velocity, cmd.steering_rate)
        self.commands.append((time.time(), time_to_ns(msg.header.stamp), *v))

    def _on_diag(self, msg):
        for s in msg.status:
            self.diag[s.name] = {kv.key: kv.value for kv in s.values}

    def spin_until(self, predicate, timeout: float = TIMEOUT) -> bool:
        return self.client.spin_until(predicate, timeout)

    def wait_stalled(self, quiet: float = 0.5) -> int:
        """The sim time at which /clock stopped (nothing new for ``quiet`` wall seconds)."""
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline:
            seen = self.clock_ns
            self.client.spin_for(quiet)
            if self.clock_ns == seen:
                return seen
        raise AssertionError("/clock never stopped")

    def commands_after(self, wall: float):
        return [c for c in self.commands if c[0] >= wall]


def within_bounds(commands) -> bool:
    return all(abs(v1) <= DEFAULT_BOUNDS.max_speed and abs(v2) <= DEFAULT_BOUNDS.max_steering_rate
               for _, _, v1, v2 in commands)


def first_state_wall(log_text: str) -> float | None:
    """The wall time (ROS log stamp) at which the controller took in its first state."""
    match = re.search(r"\[(\d+\.\d+)\] \[controller\]: first state", log_text)
    return float(match.group(1)) if match else None


def wait_finished(loop, processes, scenario) -> None:
    """The simulator ran the whole scenario and exited 0 (read from its process and log, not from
    /clock: this test's client may lag behind the loop and miss the last messages). The client
    spins meanwhile, and a little after, to take in what it was sent."""
    sim = next(p for n, p, _ in processes.procs if n == "simulator")
    assert loop.spin_until(lambda: sim.poll() is not None, TIMEOUT), "the run did not reach its end"
    loop.client.spin_for(1.0)
    assert sim.returncode == 0
    log = (processes.log_dir / "simulator.log").read_text()
    assert f"finished at t={scenario.duration:.6f} s" in log, log[-500:]


def start_loop(processes, scenario, client, controller: bool = True, simulator_extra: tuple[str, ...] = ()):
    """Planner, simulator and (by default) controller. The simulator starts its clock only once this
    test's client listens to /clock: a client that found the simulator late (a loaded machine) would
    otherwise miss a short run entirely (a CI run failed so, "the loop never started")."""
    processes.start_node("planner", planner_args(scenario))
    processes.start_node("simulator", simulator_args(scenario, 0, "lockstep")
                         + ["-p", "republish_period:=0.1", "-p", f"wait_for_nodes:=[{client.node.get_name()}]",
                            *simulator_extra])
    if controller:
        processes.start_node("controller", controller_args(scenario, "lockstep"), name="controller_a")


def test_restarted_controller_takes_over_within_the_bounds(processes, ros_client, tmp_path):
    """Finding 7: a restarted controller sent catch-up commands (v2 up to 924 rad/s)."""
    scenario = load_scenario("default", ["duration=5.0"])
    loop = Loop(ros_client, odom=False)   # a light client: it must not lag far behind the loop
    start_loop(processes, scenario, ros_client)
    assert loop.spin_until(lambda: loop.clock_ns >= 300_000_000), "the loop never started"
    a = next(p for n, p, _ in processes.procs if n == "controller_a")
    a.kill()                                 # a crash: no clean shutdown
    a.wait(10)
    killed_wall = time.time()
    stalled = loop.wait_stalled()            # lockstep: no controller, no time
    assert stalled < 5_000_000_000, "the run ended before the controller was killed"
    started_wall = time.time()
    processes.start_node("controller", controller_args(scenario, "lockstep"), name="controller_b")
    assert loop.spin_until(lambda: loop.clock_ns > stalled), "the restarted controller never took over"
    advanced_wall = next(w for w, ns in loop.clock_walls if ns > stalled)
    wait_finished(loop, processes, scenario)
    after = loop.commands_after(killed_wall)
    assert after and within_bounds(after), max(after, key=lambda c: abs(c[3]))
    first = first_state_wall((tmp_path / "logs" / "controller_b.log").read_text())
    d = loop.diag.get("controller", {})
    print(f"\nrestart at sim t={stalled * 1e-9:.3f} s: take-over {advanced_wall - first:.3f} s after the new "
          f"controller took in its first state, {advanced_wall - started_wall:.3f} s after its start (wall, "
          f"pessimistic on a loaded machine); max |v1| "
          f"{max(abs(c[2]) for c in after):.3g} m/s, max |v2| {max(abs(c[3]) for c in after):.3g} rad/s, "
          f"saturated commands {d.get('saturated_commands')}")


def test_late_controller_tracks_the_reference_at_the_current_sim_time(processes, ros_client):
    """A controller joining at sim time T = 2 s on a reference that began at 0, the car still at
    its start: its first command is the fresh law's at t = T for the state at T (no replay from 0),
    saturated at the bounds (the chapter's law asks v1 = 69 m/s there; before: sent as is)."""
    scenario = load_scenario("fig05_approxlin_sinusoid", ["duration=2.3"])
    loop = Loop(ros_client, commands=False)
    start_loop(processes, scenario, ros_client, controller=False)
    drive = ros_client.node.create_publisher(JointState, "drive_cmd", STREAM_QOS)
    period_ns = scenario.control_period_ns
    steps = 2000                              # someone else holds the car for 2 s: standing still
    for k in range(steps):
        assert loop.spin_until(lambda: k * period_ns in loop.poses and drive.get_subscription_count() > 0), k
        drive.publish(make_drive_cmd(k * period_ns, 0.0, 0.0))
    late_ns = steps * period_ns
    assert loop.spin_until(lambda: late_ns in loop.poses)
    ros_client.node.destroy_publisher(drive)
    assert loop.poses[late_ns][:2] == tuple(scenario.initial_state[:2])
    loop.listen_commands()
    joined_wall = time.time()
    processes.start_node("controller", controller_args(scenario, "lockstep"))
    # The law at t = T, fresh, for the state at T; the simulator's next state shows what it applied.
    x, y, theta, phi = scenario.initial_state
    reference = build_reference_from_spec(scenario.reference, scenario.vehicle.wheelbase, scenario.control_period,
                                          scenario.duration)
    law = make_strategy(scenario.strategy.name, scenario.vehicle.wheelbase, scenario.strategy.gains)
    fresh = law.safe_command(late_ns * 1e-9, (x, y, through_quaternion(theta), phi), reference)
    assert fresh.saturated == "speed_bound" and fresh.drive_velocity == DEFAULT_BOUNDS.max_speed
    car = Vehicle(scenario.vehicle, scenario.initial_state)
    car.step(DriveCommand(fresh.drive_velocity, fresh.steering_rate), scenario.control_period)
    assert loop.spin_until(lambda: late_ns + period_ns in loop.poses), "the late controller never answered"
    assert loop.poses[late_ns + period_ns][:2] == car.state[:2]
    assert loop.spin_until(lambda: loop.diag.get("controller", {}).get("first_state_time") == f"{late_ns * 1e-9:.9f}"
                           and int(loop.diag["controller"].get("saturated_speed_bound", "0")) >= 1)
    wait_finished(loop, processes, scenario)
    late = loop.commands_after(joined_wall) or [(0.0, late_ns, fresh.drive_velocity, fresh.steering_rate)]
    assert within_bounds(late), max(late, key=lambda c: abs(c[2]))   # those this client saw (it may join late)
    d = loop.diag["controller"]
    print(f"\nlate join at sim t={late_ns * 1e-9:.3f} s: first command v1={fresh.drive_velocity:.6g} m/s "
          f"v2={fresh.steering_rate:.6g} rad/s (the law asked "
          f"{law.command(late_ns * 1e-9, (x, y, theta, phi), reference).drive_velocity:.3g} m/s); "
          f"saturated commands {d.get('saturated_commands')} ({d.get('saturated_speed_bound', '0')} speed, "
          f"{d.get('saturated_steering_rate_bound', '0')} steering rate); "
          f"max |v1| {max(abs(c[2]) for c in late):.3g} m/s "
          f"max |v2| {max(abs(c[3]) for c in late):.3g} rad/s seen")


def test_initialpose_teleports_the_car_and_resets_the_strategy(processes, ros_client):
    scenario = load_scenario("default")
    loop = Loop(ros_client)
    # duration 0 (the later -p wins): the run lasts until the test ends, however far behind the loop
    # this client is (a finished simulator lingers a few seconds for acknowledgements, and an
    # initialpose sent then would never be handled).
    start_loop(processes, scenario, ros_client, simulator_extra=("-p", "duration:=0.0"))
    pose_pub = ros_client.node.create_publisher(PoseWithCovarianceStamped, "initialpose", 10)
    assert loop.spin_until(lambda: loop.clock_ns >= 500_000_000 and pose_pub.get_subscription_count() >= 2)
    far = PoseWithCovarianceStamped()
    far.pose.pose.position.x, far.pose.pose.orientation.w = 1e300, 1.0
    pose_pub.publish(far)                    # refused by both
    pose = PoseWithCovarianceStamped()
    pose.pose.pose.position.x, pose.pose.pose.position.y, pose.pose.pose.orientation.w = 0.3, 0.2, 1.0
    sent_at = loop.clock_ns
    pose_pub.publish(pose)
    assert loop.spin_until(lambda: loop.diag.get("controller", {}).get("initialpose_resets") == "1"
                           and loop.diag.get("controller", {}).get("dropped_initialpose_workspace_bound") == "1")
    assert loop.spin_until(lambda: loop.diag.get("simulator", {}).get("dropped_initialpose_workspace_bound") == "1")

    def teleported() -> bool:   # the client may lag behind the loop: wait for it to take the states in
        return any(ns >= sent_at and abs(p[0] - 0.3) < 0.01 and abs(p[1] - 0.2) < 0.01 for ns, p in loop.poses.items())

    assert loop.spin_until(teleported), "the car never appeared at the initialpose"
    assert all(abs(p[0]) < 10 for p in loop.poses.values())
    assert loop.spin_until(lambda: loop.clock_ns >= sent_at + 1_000_000_000), "the run stopped after the reset"
    assert within_bounds(loop.commands)
