"""Faults of the realtime loop at 1 kHz, each node in its own process (issue 9, item 6).

Stopping times are checked in sim time (stamps), never in wall time.
"""
from __future__ import annotations

import math
import os
import signal

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from car_common.bounds import DEFAULT_BOUNDS
from car_common.ros.codecs import make_drive_cmd, time_to_ns
from car_tools.ros_run import controller_args, planner_args
from car_tools.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
PERIOD_NS = 1_000_000  # 1 kHz, the default control period


class Watch:
    """What the test sees: odometry (stamp, x, y, speed), commands and the latest diagnostics."""

    def __init__(self, client):
        self.odom: list[tuple[int, float, float, float]] = []
        self.commands: list[tuple[int, float, float]] = []
        self.diag: dict[str, dict[str, str]] = {}
        node = client.node
        node.create_subscription(Odometry, "odom", self._on_odom, QOS)
        node.create_subscription(JointState, "drive_cmd", self._on_cmd, QOS)
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)

    def _on_odom(self, m):
        self.odom.append((time_to_ns(m.header.stamp), m.pose.pose.position.x, m.pose.pose.position.y,
                          m.twist.twist.linear.x))

    def _on_cmd(self, m):
        if len(m.velocity) >= 2:
            self.commands.append((time_to_ns(m.header.stamp), m.velocity[0], m.velocity[1]))

    def _on_diag(self, m):
        for status in m.status:
            self.diag[status.name] = {kv.key: kv.value for kv in status.values}

    def value(self, node: str, key: str, default: str = "") -> str:
        return self.diag.get(node, {}).get(key, default)

    def moving(self) -> bool:
        """The car drives, half a second of sim time into the run at least."""
        return len(self.odom) > 10 and abs(self.odom[-1][3]) > 0.05 and self.odom[-1][0] > 500 * PERIOD_NS


def _scenario():
    # The default scenario (dynamic feedback linearization, l = 0.1 m, 1 kHz) with a short
    # reference, so the controller takes it in quickly.
    return load_scenario("default", ["duration=8"])


def _simulator_args(scenario, cmd_timeout: float) -> list[str]:
    return ["-p", "mode:=realtime", "-p", f"wheelbase:={scenario.vehicle.wheelbase}",
            "-p", f"initial_state:={list(scenario.initial_state)}", "-p", f"cmd_timeout:={cmd_timeout}"]


def _start_controller(processes, client, watch, scenario, name="controller"):
    watch.diag.pop("controller", None)
    proc = processes.start_node("controller", controller_args(scenario, "realtime"), name=name)
    assert client.spin_until(lambda: watch.value("controller", "reference") == "ok", 60.0), \
        f"the controller never reported its reference: {watch.diag.get('controller')}"
    return proc


def _law_commands_since(watch, stamp_ns: int) -> list[tuple[int, float, float]]:
    return [c for c in watch.commands if c[0] >= stamp_ns and c[1] != 0.0]


def test_controller_killed_the_car_stops_within_cmd_timeout_plus_one_period(processes, ros_client):
    scenario = _scenario()
    cmd_timeout = 0.2
    watch = Watch(ros_client)
    processes.start_node("planner", planner_args(scenario))
    controller = _start_controller(processes, ros_client, watch, scenario)
    processes.start_node("simulator", _simulator_args(scenario, cmd_timeout))
    assert ros_client.spin_until(watch.moving, 30.0), "the car never drove"
    os.kill(controller.pid, signal.SIGKILL)
    controller.wait(10)
    killed_at = len(watch.odom)
    assert ros_client.spin_until(lambda: watch.value("simulator", "watchdog_trips", "0") != "0", 20.0)
    last_command_ns = int(round(float(watch.value("simulator", "last_command_sim_time")) * 1e9))
    horizon_ns = last_command_ns + int(round(cmd_timeout * 1e9)) + 100 * PERIOD_NS
    assert ros_client.spin_until(lambda: watch.odom[-1][0] >= horizon_ns, 30.0)  # the observer caught up
    after = [o for o in watch.odom[killed_at:] if o[0] > last_command_ns]
    stopped = [o for o in after if o[3] == 0.0]
    assert stopped, "the car never stopped"
    stop_ns = stopped[0][0]
    assert stop_ns - last_command_ns <= int(round(cmd_timeout * 1e9)) + PERIOD_NS, \
        f"stopped {(stop_ns - last_command_ns) * 1e-9:.4f} s of sim time after the last command"
    # From then on the car stands still: v1 = 0 applied, the position held.
    still = [o for o in watch.odom if o[0] >= stop_ns]
    assert all(o[3] == 0.0 for o in still) and len({(o[1], o[2]) for o in still[1:]}) == 1


def test_simulator_stalled_resumes_without_catch_up_and_reports_the_overrun(processes, ros_client, tmp_path):
    watch = Watch(ros_client)
    sim = processes.start_node("simulator", ["-p", "mode:=realtime", "-p", "cmd_timeout:=5.0"])
    pub = ros_client.node.create_publisher(JointState, "drive_cmd", QOS)
    ros_client.node.create_timer(0.02, lambda: pub.publish(make_drive_cmd(0, 1.0, 0.0)))
    assert ros_client.spin_until(lambda: watch.moving() and watch.value("simulator", "steps") != "", 30.0)
    os.kill(sim.pid, signal.SIGSTOP)      # /clock stalls
    try:
        ros_client.spin_for(1.0)
    finally:
        os.kill(sim.pid, signal.SIGCONT)
    stalled_at = len(watch.odom)
    assert ros_client.spin_until(lambda: int(watch.value("simulator", "realtime_overruns", "0")) >= 1, 10.0), \
        watch.diag.get("simulator")
    ros_client.spin_for(1.0)
    # No burst: the ~1000 missed ticks were skipped, so sim time did not catch up with the wall
    # clock (a loaded machine can only make sim time slower still).
    # (The simulator's own count: a check on the observer's wall clock would fail when the observer,
    # not the simulator, lags.)
    assert int(watch.value("simulator", "realtime_skipped_ticks", "0")) >= 500
    # It resumed: new states, one period apart, and the car drives on.
    resumed = watch.odom[stalled_at:]
    assert len(resumed) > 100 and resumed[-1][1] > watch.odom[stalled_at - 1][1]
    stamps = [o[0] for o in resumed]
    assert all(b - a == PERIOD_NS for a, b in zip(stamps, stamps[1:]) if b > a)
    processes.stop("simulator")
    assert "realtime overrun" in (tmp_path / "logs" / "simulator.log").read_text(errors="replace")


def _assert_takes_over(client, watch, since_ns: int) -> None:
    """The (new) controller answers states with its law: commands from it, the car moving, and
    no unpaired odometry piling up."""
    assert client.spin_until(lambda: len(_law_commands_since(watch, since_ns)) > 200 and watch.moving(), 60.0), \
        f"the controller did not take over: {watch.diag.get('controller')}"
    keys = ("dropped_unpaired_odom", "dropped_unpaired_joint_states", "strategy_calls")
    before = {k: int(watch.value("controller", k, "0")) for k in keys}
    # Later diagnostics (2 Hz of wall time, later still to a lagging client): states keep pairing
    # and the law keeps being called, more often than halves of states go unpaired. (The bug: after
    # a backlog the two streams stayed offset and never paired again. A controller starved on this
    # 2-core machine may still lose some messages to its KEEP_LAST depth; those are counted.)
    def pairing() -> bool:
        now = {k: int(watch.value("controller", k, "0")) for k in keys}
        calls = now["strategy_calls"] - before["strategy_calls"]
        unpaired = sum(now[k] - before[k] for k in keys[:2])
        return calls >= 200 and calls > unpaired

    assert client.spin_until(pairing, 60.0), f"states not pairing: {before} -> {watch.diag.get('controller')}"
    # Its commands are finite and within the input guard's bounds (car_common.bounds): on a loaded
    # machine a starved controller holds a steering rate for tens of ms and dynamic feedback
    # linearization, far from a time-indexed reference, can ask for far more; it is saturated.
    commands = _law_commands_since(watch, since_ns)
    assert all(math.isfinite(v1) and math.isfinite(v2) for _, v1, v2 in commands)
    assert all(abs(v1) <= DEFAULT_BOUNDS.max_speed and abs(v2) <= DEFAULT_BOUNDS.max_steering_rate
               for _, v1, v2 in commands), max(commands, key=lambda c: abs(c[2]))


def test_controller_restarted_takes_over(processes, ros_client):
    scenario = _scenario()
    watch = Watch(ros_client)
    processes.start_node("planner", planner_args(scenario))
    first = _start_controller(processes, ros_client, watch, scenario, name="controller1")
    processes.start_node("simulator", _simulator_args(scenario, 0.5))
    assert ros_client.spin_until(watch.moving, 30.0)
    os.kill(first.pid, signal.SIGKILL)
    first.wait(10)
    ros_client.spin_for(2.0)  # the observer takes in what the first controller sent
    restart_ns = max(c[0] for c in watch.commands) + 1
    _start_controller(processes, ros_client, watch, scenario, name="controller2")
    _assert_takes_over(ros_client, watch, restart_ns)


def test_controller_started_late_takes_over_and_drives_forward(processes, ros_client):
    scenario = _scenario()
    watch = Watch(ros_client)
    processes.start_node("planner", planner_args(scenario))
    processes.start_node("simulator", _simulator_args(scenario, 0.5))
    assert ros_client.spin_until(lambda: len(watch.odom) > 500, 30.0)  # the sim runs alone a while
    _start_controller(processes, ros_client, watch, scenario)
    _assert_takes_over(ros_client, watch, 0)
    # It drives forward, as the reference does: the car does not drive backwards.
    assert sum(v1 for _, v1, _ in _law_commands_since(watch, 0)[:500]) > 0
