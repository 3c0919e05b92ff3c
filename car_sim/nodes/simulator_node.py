"""Kinematic simulator node (executable ``simulator``): a thin ROS shell around
:class:`car_sim.stepper.SimulatorCore`.

Publishes ``odom``, ``joint_states``, ``/clock`` and ``/diagnostics``; subscribes ``drive_cmd``
(the chapter's inputs), ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped with
``cmd_vel_stamped:=true``; yaw-rate convention, turned into a steering set-point
atan(l * yaw_rate / v1) through the steering actuator model; in realtime it overrides ``drive_cmd``
while fresh: :mod:`car_sim.nodes.cmd_vel`) and ``initialpose``.

Modes (design.md, "Time and stepping"):
- ``lockstep``: publish the state at t_k, wait for the drive_cmd stamped t_k, integrate to t_k+1.
  While waiting, the state is re-published every ``republish_period`` wall seconds, so a
  controller that joins late never deadlocks the loop.
- ``realtime``: one step every ``control_period / real_time_factor`` wall seconds, at every
  valid period and rate, with the latest command: every input that arrived before a tick
  (``drive_cmd``, ``cmd_vel``, ``initialpose``) is taken before it steps. A command is never held
  beyond ``cmd_timeout`` (sim time): the car stops (v1 = 0) within ``cmd_timeout`` plus one period.
  Between ticks the loop waits on its inputs instead of spinning (see :func:`run_realtime`); a
  tick more than one period late (the process was stalled) is an overrun: the missed ticks are
  skipped, not caught up in a burst, counted on ``/diagnostics`` and logged. The rate, period
  jitter, overruns and CPU use are logged at the end (and on SIGINT), from statistics in
  bounded memory.

Input guard (design.md, "Time and stepping"; bounds of :mod:`car_common.bounds` as the parameters
``max_speed``, ``max_steering_rate``, ``max_steering_angle``, ``workspace``): a ``drive_cmd`` or
``cmd_vel`` beyond them (non-finite, |v1| > max_speed, |v2| > max_steering_rate, a steering-angle
set-point, or the one a yaw rate asks for, beyond max_steering_angle) is dropped, counted by reason
(``dropped_<reason>`` on ``/diagnostics``) and never integrated; an ``initialpose`` that is
non-finite (``dropped_malformed_initialpose``) or outside the workspace
(``dropped_initialpose_workspace_bound``) is refused. The published state never leaves the
bounds: |phi| is held at max_steering_angle, a set-point is approached at max_steering_rate at
most, and at the workspace edge the car stops where it is (the step that would leave it is not
taken; ``guard_workspace_bound`` counts them). ``initial_state`` must lie within the bounds.

A car towing N trailers (``trailers``: d_1..d_N, m; ``initial_trailer_headings``: their start
headings, empty = aligned with the car): the car and its trailers are integrated together
(:mod:`car_sim.trailers`; the actuator non-idealities act on the car's inputs as without trailers),
``joint_states`` adds ``hitch_1..hitch_N`` with the hitch angles beta_i = theta_{i-1} - theta_i
(positions, rad, measured exactly: no noise, bias or quantisation) and their rates (rad/s), and a
step ending with some |beta_i| >= pi/2 (jackknife) is counted as ``guard_jackknife``. An
``initialpose`` lines the trailers up behind the car.

With ``duration`` > 0 the node exits (code 0) once the state at ``duration`` has been published
(and, in lockstep, answered). Invalid parameters are refused at start-up with a message naming
the parameter and its valid range (exit code 2).

Example::

    simulator --ros-args -p wheelbase:=1.0 -p "initial_state:=[0.0, 0.0, 0.0, 0.4]" -p mode:=realtime
"""
from __future__ import annotations

import math
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from car_common.bounds import bounds_from, pose_problem
from car_common.contract import CLOCK, DIAGNOSTICS, DRIVE_CMD, INITIAL_POSE, JOINT_STATES, ODOM
from car_common.frames import quaternion_to_yaw
from car_common.parameters import help_lines
from car_common.ros.codecs import WorldWire, ns_to_time
from car_common.ros.loops import SubscriptionPoller, spin_lockstep, wait_for_acks
from car_common.ros.params import ParameterUpdates, declare
from car_common.ros.qos import STREAM_QOS
from car_common.ros.startup import create_node, freeze_heap
from car_common.types import DriveCommand
from car_sim.nodes.cmd_vel import CmdVelInput
from car_sim.nodes.realtime import RealtimeTicks, run_realtime
from car_sim.nodes.simulator_params import PARAMETERS, initial_state, vehicle_config
from car_sim.stepper import LOCKSTEP, REALTIME, SimulatorCore
from car_sim.vehicle import Vehicle, initial_state_problem

INF = math.inf


def help_text() -> str:
    return "\n".join([__doc__, "Parameters (--ros-args -p name:=value):", *help_lines(PARAMETERS)])


class SimulatorNode(Node):
    def __init__(self) -> None:
        super().__init__("simulator")
        self.p = declare(self, PARAMETERS)
        self.parameters = ParameterUpdates(self, PARAMETERS, self.p)   # every one read-only: refusals
        try:
            config = vehicle_config(self.p)
            config.validate()
        except ValueError as exc:   # the trailers' check names VehicleConfig.trailers
            text = str(exc)
            raise ValueError(f"parameter 'trailers'{text[len('trailers'):]}" if text.startswith("trailers")
                             else text) from None
        self.bounds = bounds_from(self.p)
        problem = initial_state_problem(self.bounds, self.p["initial_state"])
        if problem:
            raise ValueError(problem.replace("initial_state", "parameter 'initial_state'", 1))
        self.core = SimulatorCore(Vehicle(config, initial_state(self.p), self.bounds),
                                  int(round(self.p["control_period"] * 1e9)), self.p["mode"],
                                  int(round(self.p["cmd_timeout"] * 1e9)), self.bounds)
        self.end_ns = int(round(self.p["duration"] * 1e9))
        self.finished = False

        reliable = STREAM_QOS
        self.odom_pub = self.create_publisher(Odometry, ODOM, reliable)
        self.joint_pub = self.create_publisher(JointState, JOINT_STATES, reliable)
        self.clock_pub = self.create_publisher(Clock, CLOCK, reliable)
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        # Raw: the hot path reads the fields straight from the CDR (car_common.ros.codecs).
        self.drive_sub = self.create_subscription(JointState, DRIVE_CMD, self.on_drive_cmd, reliable, raw=True)
        self.cmd_vel = CmdVelInput(self, self.core, self.p["cmd_vel_stamped"], self.core.cmd_timeout_ns, self._submit)
        self.cmd_vel_sub = self.cmd_vel.subscription
        self.initial_pose_sub = self.create_subscription(PoseWithCovarianceStamped, INITIAL_POSE,
                                                         self.on_initial_pose, 10)
        self.create_timer(1.0, self.publish_diagnostics)

        self._last_publish_wall = 0.0
        self._first_publish_wall: float | None = None
        # Serialized-message templates refilled every step (no Python message objects).
        self.wire = WorldWire(self.p["odom_frame"], self.p["base_frame"], 1.0 / config.wheel_radius,
                              trailers=len(config.trailers))
        self.started = False
        # Realtime: one step per core.period / real_time_factor wall s.
        self.ticks = RealtimeTicks(self.core.period / self.p["real_time_factor"], self.get_logger())
        if self.p["mode"] == LOCKSTEP:
            self.create_timer(self.p["republish_period"], self.on_republish)
        self.get_logger().info(
            f"simulator: {config.model}, l={config.wheelbase} m"
            f"{f', trailers {list(config.trailers)} m' if config.trailers else ''}, mode={self.p['mode']}, "
            f"period={self.core.period} s, profile={self.p['profile']}")

    # -- publishing ----------------------------------------------------------------------------
    def publish_state(self) -> None:
        """odom, joint_states, then /clock for the current instant, serialized straight into
        templates (car_common.ros.codecs.WorldWire): the same messages as ``make_odom`` builds."""
        t = self.core.time_ns
        m = self.core.measure()
        wire = self.wire
        self.odom_pub.publish(wire.encode_odom(t, m))
        self.joint_pub.publish(wire.encode_joint_states(t, m))
        # /clock last: the controller answers from odom and joint_states, so publishing the
        # clock overlaps with its work instead of delaying it.
        self.clock_pub.publish(wire.encode_clock(t))
        self._last_publish_wall = time.monotonic()
        if self._first_publish_wall is None:
            self._first_publish_wall = self._last_publish_wall

    def publish_diagnostics(self) -> None:
        self.cmd_vel.check_publishers()
        c = self.core
        status = DiagnosticStatus(name="simulator", hardware_id="car_like_robot")
        status.level = DiagnosticStatus.WARN if (c.dropped or c.watchdog.stopped) else DiagnosticStatus.OK
        status.message = "watchdog stopped the car" if c.watchdog.stopped else (
            "finished" if self.finished else "running")
        values = {"mode": c.mode, "sim_time": f"{c.time_ns * 1e-9:.9f}", "steps": str(c.steps),
                  "accepted_commands": str(c.accepted), "dropped_commands": str(sum(c.dropped.values())),
                  "watchdog_trips": str(c.watchdog.trips), "realtime_overruns": str(self.ticks.clock.overruns),
                  "last_drop": c.last_drop, "cmd_vel_type": self.cmd_vel.type_name,
                  "drive_cmd_overridden": str(self.cmd_vel.overridden)}
        if c.mode == REALTIME:
            values.update(self.ticks.values(c.command_time_ns))
        values.update({f"dropped_{k}": str(v) for k, v in sorted(c.dropped.items())})
        values.update({f"guard_{k}": str(v) for k, v in sorted(c.vehicle.guards.items())})
        if c.vehicle.guards:
            status.level = DiagnosticStatus.WARN
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = ns_to_time(c.time_ns)
        self.diag_pub.publish(msg)

    # -- lockstep ---------------------------------------------------------------------------------
    def on_republish(self) -> None:
        if self.finished:
            return
        if not self.started:
            if not self.subscribers_ready():
                return
            self.started = True
            self.publish_state()
            return
        if self.core.awaiting_command and time.monotonic() - self._last_publish_wall >= self.p["republish_period"]:
            self.publish_state()

    def subscribers_ready(self) -> bool:
        n = self.p["wait_for_subscribers"]
        if n == 0 and not self.p["wait_for_nodes"]:
            return True
        state_ok = all(pub.get_subscription_count() >= n for pub in (self.odom_pub, self.joint_pub, self.clock_pub))
        cmd_ok = self.drive_sub.get_publisher_count() >= 1 and self.count_subscribers(DRIVE_CMD) >= n
        return state_ok and cmd_ok and self.awaited_nodes_listen()

    def awaited_nodes_listen(self) -> bool:
        """Whether every node of ``wait_for_nodes`` subscribes to /clock."""
        wanted = set(self.p["wait_for_nodes"] or [])
        if not wanted:
            return True
        return wanted <= {info.node_name for info in self.get_subscriptions_info_by_topic(CLOCK)}

    def _after_command(self) -> None:
        if self.end_ns and self.core.time_ns >= self.end_ns:
            self.finish()
            return
        self.core.advance()
        self.publish_state()

    # -- realtime (car_sim.nodes.realtime) ----------------------------------------------------------
    def start_realtime(self, now_s: float) -> None:
        """Publish the state at t=0 and schedule the first step one tick period later."""
        self.started = True
        self.ticks.start(now_s)
        self.publish_state()

    def on_realtime_tick(self, now_s: float) -> None:
        """The due tick: step one period with the latest command (taken before this call)."""
        if self.finished:
            return
        self.ticks.tick(now_s, self.core.time_ns * 1e-9)
        self._after_command()

    # -- inputs ---------------------------------------------------------------------------------
    def on_drive_cmd(self, data: bytes) -> None:
        command, stamp_ns, reason = self.wire.decode_drive_cmd(data)
        if command is None:
            self.core.drop(reason)
            return
        if self.cmd_vel.overrides_drive_cmd():
            return
        self._submit(command, stamp_ns)

    def _submit(self, command: DriveCommand, stamp_ns: int) -> None:
        if self.finished or not self.started:
            self.core.drop("not_running")
            return
        accepted = self.core.submit(command, stamp_ns)
        if accepted and self.core.mode == LOCKSTEP:
            self._after_command()

    def on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        p = msg.pose.pose
        q = p.orientation
        values = [p.position.x, p.position.y, q.x, q.y, q.z, q.w]
        if not all(math.isfinite(v) for v in values) or (q.x == q.y == q.z == q.w == 0.0):
            self.core.drop("malformed_initialpose")
            return
        theta = quaternion_to_yaw(q.x, q.y, q.z, q.w)
        problem = pose_problem(self.bounds, p.position.x, p.position.y, theta)
        if problem:
            self.core.drop(f"initialpose_{problem}")
            self.get_logger().warning(f"initialpose refused ({problem}): x={p.position.x:g} y={p.position.y:g}, "
                                      f"workspace |x|, |y| <= {self.bounds.workspace:g} m")
            return
        self.core.reset((p.position.x, p.position.y, theta, 0.0))
        self.get_logger().info(f"initialpose: reset to x={p.position.x:.3f} y={p.position.y:.3f}")
        self.publish_state()

    def finish(self) -> None:
        self.finished = True
        self.publish_diagnostics()
        wall = time.monotonic() - self._first_publish_wall if self._first_publish_wall else 0.0
        rate = self.core.steps / wall if wall > 0 else 0.0
        self.get_logger().info(f"finished at t={self.core.time_ns * 1e-9:.6f} s after {self.core.steps} steps "
                               f"in {wall:.3f} s wall ({rate:.1f} steps/s)")
        # Realtime statistics over the steady state: the first second (DDS matching, first
        # deliveries to new readers) is left out, and said so.
        if self.core.mode == REALTIME and self.ticks.stats.count > 2:
            self.get_logger().info(self.ticks.summary())


def main(argv: list[str] | None = None) -> int:
    node, code = create_node("simulator", SimulatorNode, argv, help_text)
    if node is None:
        return code
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    poller: SubscriptionPoller | None = None

    def running() -> bool:
        return node.context.ok() and not node.finished

    freeze_heap()
    try:
        if node.core.mode == REALTIME:
            poller = SubscriptionPoller(node, [node.drive_sub, node.cmd_vel_sub, node.initial_pose_sub], executor)
            run_realtime(node, executor, poller)
        else:
            # the hot path: wait for the drive_cmd answering the state (after the start)
            poller = SubscriptionPoller(node, [node.drive_sub], executor)
            spin_lockstep(executor, poller, running, lambda: node.started)
        if node.finished:
            # after the last state: wait until the reliable subscribers (the recorder, behind the
            # loop) have acknowledged every state still in flight (DDS acknowledges at the writer's
            # next heartbeat: 1.6-2.4 s measured here, at most ACK_TIMEOUT_S)
            wait_for_acks([node.odom_pub, node.joint_pub, node.clock_pub])
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        _stopped(node)
    except Exception as exc:  # noqa: BLE001 - never die silently
        if not node.context.ok():  # SIGINT shut the context down under a publish: a clean stop
            _stopped(node)
            return 0
        print(f"simulator: error: {exc}", file=sys.stderr)
        return 1
    finally:
        if poller is not None:
            poller.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _stopped(node: SimulatorNode) -> None:
    """Stopped by a signal: say where, with the realtime statistics so far."""
    summary = f"; {node.ticks.summary()}" if node.core.mode == REALTIME and node.started else ""
    print(f"simulator: stopped at t={node.core.time_ns * 1e-9:.6f} s after {node.core.steps} steps{summary}",
          file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
