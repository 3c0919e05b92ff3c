"""Controller node (executable ``controller``): runs one registered strategy on the simulator's state.

A thin ROS shell: it decodes ``odom`` and ``joint_states``, pairs them by header stamp (exact
integer nanoseconds, :mod:`car_control.state_pairing`), hands states and references to a
:class:`car_control.command_policy.CommandPolicy` (the answering rules around the strategy's
:meth:`car_control.strategies.base.Strategy.safe_command`) and publishes the command it returns on
``drive_cmd``: ``(v1, v2)`` stamped like the state (:class:`car_common.ros.codecs.ControlWire`
reads the states and writes the command straight as CDR); the
law is evaluated at ``t = stamp_ns * 1e-9`` s (absolute sim time), exactly as the headless runner does.

Parameters (``--ros-args -p name:=value`` or ``--params-file config/strategies/<name>.yaml``): the
list with defaults and valid ranges is printed by ``controller --help`` (generated from the
declarations in :mod:`car_control.nodes.controller_params`): ``strategy``, every
``<strategy>.<gain>`` of every registered strategy, ``wheelbase``, ``mode``, ``control_period``,
``reference_timeout``, ``state_timeout``, ``trailers`` and the input guard's four bounds (:mod:`car_common.bounds`).

A car towing N trailers (``trailers``: d_1..d_N, m, set at start-up): the state handed to the
strategy is ``(x, y, theta, phi, theta_1..theta_N)``, the headings decoded from the ``hitch_1..hitch_N``
positions of ``joint_states`` (:meth:`car_common.ros.codecs.ControlWire.state`; a law without
``uses_trailers`` is given the car's four values by ``safe_command``); a joint state lacking them is
dropped and counted (``dropped_joint_states_without_hitches``).

Run-time changes: setting ``strategy``, ``wheelbase`` or a gain of the active strategy builds a
NEW strategy from a clean state (``reset``), logs the switch and reports it on ``/diagnostics``
(``last_switch``); gains of inactive strategies are validated and kept. Unknown strategy names are
refused listing the known ones, bad gains are refused naming ``<strategy>.<gain>`` and its range,
``mode`` and ``control_period`` are refused after start-up. At start-up an invalid value makes the
node exit with code 2 and the message. A strategy whose module fails to import is left out
(selecting it is refused with the import error).

Topics: subscribes ``odom``, ``joint_states`` (reliable, volatile, depth 100) and, latched
(reliable, TRANSIENT_LOCAL, depth 1), ``reference_trajectory``, ``reference_path``, ``goal_pose``
(all three always; the active strategy's ``reference_kind`` picks one; messages are rebuilt into
``SampledTrajectory`` / ``reference.builder.path_from_points`` / ``Goal`` exactly as the headless builder makes
them, see :mod:`car_control.nodes.reference_wire`), and ``reference_spec`` (std_msgs/String, latched): a
planner's description of its trajectory, from which the controller builds the same lazy
``CurveTrajectory`` the headless runner samples (O(1), bounded memory); it replaces a trajectory
received before, and the planner's head of the table on ``reference_trajectory`` is then ignored.
A trajectory from another publisher (no spec, or not the head of the spec in use) is interpolated
as received. Publishes ``drive_cmd`` (reliable, depth 5000: ``STREAM_QOS``) and
``/diagnostics`` (status ``controller``, 2 Hz wall time and at every switch).

Answering: :class:`car_control.command_policy.CommandPolicy`, the rules the headless runner uses
too (its docstring states them): a stamp answered once (re-published: the cached command; lower: a
new run), realtime answers the newest state, a missing reference holds the first state up to
``reference_timeout`` wall s; zero commands (``zero_<reason>``) for a missing or stale reference, a
bad or out-of-bounds state, a failing law, a stale state (realtime); saturation counted;
``initialpose`` resets the strategy; a late join tracks the reference at the current sim time.
Malformed references and references with a point outside the workspace
(``dropped_<kind>_workspace_bound``) are dropped, the previous one stays in use. Nothing published
is non-finite or beyond the bounds (set the same bounds on the simulator, which drops commands).

Stopping: SIGINT or SIGTERM ends the loop; the node then waits (at most 3 s,
:func:`car_common.ros.loops.wait_for_acks`) until every reliable subscriber has acknowledged the
commands still in flight, so a recorder that is behind the loop still gets the last ones, and
exits with code 0.
"""
from __future__ import annotations

import dataclasses
import sys
from typing import Any, Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from car_common.bounds import WORKSPACE_BOUND, bounds_from, reference_points_problem
from car_common.contract import DIAGNOSTICS, DRIVE_CMD, INITIAL_POSE, JOINT_STATES, ODOM
from car_common.contract import REFERENCE_SPEC as SPEC_TOPIC
from car_common.ros.codecs import ControlWire, JointStateFields, OdomPose
from car_common.ros.loops import SubscriptionPoller, spin_answering, spin_lockstep, wait_for_acks
from car_common.ros.params import ParameterUpdates, declare
from car_common.ros.qos import LATCHED, STATE_QOS, STREAM_QOS
from car_common.ros.startup import create_node, freeze_heap, stop_on_signals
from car_control.command_policy import Command, CommandPolicy
from car_control.nodes.controller_diagnostics import controller_diagnostics
from car_control.nodes.controller_params import (
    LOCKSTEP,
    REBUILDING,
    change_summary,
    controller_specs,
    describe_parameters,
    discover_strategies,
    gain_owners,
    make_strategy,
)
from car_control.nodes.reference_wire import REFERENCE_WIRE
from car_control.reference.kinds import REFERENCE_KINDS, ReferenceKind
from car_control.reference.spec import is_head_of, spec_to_trajectory
from car_control.state_pairing import StatePairing
from car_control.strategies.base import Strategy

PAIR_BUFFER = 16            # unmatched odom / joint_states kept, per topic
REALTIME_PAIR_BUFFER = 100  # realtime: a whole queue (STATE_QOS depth), so a backlog drained one topic
                            # after the other still pairs
REALTIME_SERVICE_PERIOD = 0.01  # s of wall time: realtime executor pass (node clock, references, ...)
DIAGNOSTICS_PERIOD = 0.5    # s of wall time
HOUSEKEEPING_PERIOD = 0.05  # s of wall time (expiry of a held lockstep state)

REFERENCE_TOPICS = {kind: row.topic for kind, row in REFERENCE_KINDS.items()}  # the table of reference kinds

# --------------------------------------------------------------------------- the node
class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__("controller")
        self.available, self.unavailable = discover_strategies()
        specs = controller_specs(self.available, self.unavailable)
        self.gain_owner = gain_owners(specs)   # "<strategy>.<gain>" -> strategy
        self._values = declare(self, specs)    # ValueError (refused at start-up) names the parameter
        self.bounds = bounds_from(self._values)
        self.mode = self._values["mode"]
        self.wire = ControlWire(len(self._values["trailers"]))

        # The answering rules (pure, shared with the headless runner) and the pairing of the halves.
        self.policy = CommandPolicy(make_strategy(self._values), self.bounds, self._values["reference_timeout"],
                                    self._values["state_timeout"], lockstep=self.mode == LOCKSTEP,
                                    decode=lambda pair: self.wire.state(*pair), log=self._log)
        self.counts = self.policy.counts   # states, commands, resent, strategy_calls, switches, ...
        self.pairing: StatePairing[OdomPose, JointStateFields] = StatePairing(
            PAIR_BUFFER if self.mode == LOCKSTEP else REALTIME_PAIR_BUFFER, self.policy.dropped)
        self._sent: Command | None = None   # the command last serialized, and its drive_cmd bytes
        self._sent_wire = b""
        self.last_switch = f"started with {self.strategy.name}"
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)

        self.cmd_pub = self.create_publisher(JointState, DRIVE_CMD, STREAM_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        # Raw: the hot path reads stamp, pose and steering straight from the CDR (ControlWire).
        self.odom_sub = self.create_subscription(Odometry, ODOM, self._on_odom, STATE_QOS, raw=True)
        self.js_sub = self.create_subscription(JointState, JOINT_STATES, self._on_joint_states, STATE_QOS, raw=True)
        # The spec first (a planner's spec usually arrives before its head then). Then one
        # subscription per kind of the table (car_control.nodes.reference_wire); raw where the
        # decoder reads the CDR: a big trajectory is read with numpy views
        # (trajectory_wire.trajectory_arrays_from_cdr), not deserialized into Python point objects.
        self.create_subscription(String, SPEC_TOPIC, self._on_spec, LATCHED)
        for kind, wire in REFERENCE_WIRE.items():
            self.create_subscription(wire.message_type, wire.topic,
                                     lambda msg, kind=kind: self._on_reference(kind, msg),
                                     LATCHED, raw=wire.raw)
        self.create_subscription(PoseWithCovarianceStamped, INITIAL_POSE, self._on_initial_pose, 10)
        self.parameters = ParameterUpdates(self, specs, self.values, self._check_parameters,
                                           self._apply_parameters)
        self.create_timer(DIAGNOSTICS_PERIOD, self.publish_diagnostics, clock=self._wall)
        if self.mode == LOCKSTEP:
            self.create_timer(HOUSEKEEPING_PERIOD, self._housekeeping, clock=self._wall)
        # realtime: main()'s loop (run_realtime) answers the latest state and runs _on_control_tick
        self.get_logger().info(f"controller: strategy {self.strategy.name} ({self.policy.kind.value} "
                               f"reference), mode {self.mode}, wheelbase {self.values['wheelbase']} m")
        if self.unavailable:
            self.get_logger().warning("unavailable strategies: " + "; ".join(
                f"{k}: {v}" for k, v in self.unavailable.items()))

    # -- parameters -----------------------------------------------------------------------------
    def _check_parameters(self, values: dict[str, Any], changed: set[str]) -> tuple[Any, str]:
        """On-set (no side effect): ``(new strategy or None, what changed)``. Setting ``strategy``,
        ``wheelbase`` or a gain of the active strategy builds a new strategy (ValueError refuses)."""
        own, touched, what = change_summary(changed, self.gain_owner)
        rebuild = bool(own & REBUILDING) or values["strategy"] in touched
        return (make_strategy(values) if rebuild else None), what

    def _apply_parameters(self, values: dict[str, Any], changed: set[str], prepared: tuple[Any, str]) -> None:
        """Post-set: the accepted values take effect; a new strategy replaces the old one (a held
        state is then answered by it; a re-published state already answered keeps its command)."""
        new, what = prepared
        self.values = values
        if new is not None:
            old = self.strategy.name
            latest = self.policy.latest_stamp()
            t = "" if latest is None else f" at t={latest * 1e-9:.6f} s"
            self.last_switch = f"{old} -> {new.name}{t} (set {what})"
            self.counts["switches"] += 1
            self.get_logger().info(f"strategy switch: {self.last_switch}; gains {dataclasses.asdict(new.gains)}")
            answer = self.policy.switch(new)
            self.publish_diagnostics()
            self._publish(answer)

    @property
    def values(self) -> dict[str, Any]:
        """The parameter values in use (the timeouts are the policy's)."""
        return self._values

    @values.setter
    def values(self, values: dict[str, Any]) -> None:
        self._values = values
        self.policy.reference_timeout_s = values["reference_timeout"]
        self.policy.state_timeout_s = values["state_timeout"]

    @property
    def strategy(self) -> Strategy:
        return self.policy.strategy

    # -- references -----------------------------------------------------------------------------
    def _on_reference(self, kind: ReferenceKind, msg: Any) -> None:
        """A reference of ``kind`` (decoded by the table of kinds): dropped when malformed or leaving
        the workspace, else handed to the policy. The head of the trajectory a spec in use already
        describes is ignored (the spec's object holds it)."""
        wire = REFERENCE_WIRE[kind]
        reference, reason = wire.decode(msg)
        if reference is None:
            return self._drop_reference(kind, reason)
        if self._outside_workspace(kind, reference):
            return
        if kind is ReferenceKind.TRAJECTORY:
            if is_head_of(reference, self.policy.references[kind]):
                self.counts["received_trajectory_head"] += 1
                return
            return self._set_trajectory(reference, f"{len(reference)} samples")
        sizes = wire.counts(reference, msg)
        self._set_reference(kind, reference, ", ".join(f"{v} {k}" for k, v in sizes.items()) or str(reference))

    def _on_spec(self, msg: String) -> None:
        """A planner's ``reference_spec``: build the lazy trajectory it describes (O(1)), the
        object the headless runner samples; it replaces any trajectory received before."""
        trajectory, reason = spec_to_trajectory(msg.data)
        if trajectory is None:
            self.policy.drop("reference_spec", f"{SPEC_TOPIC}: {reason}")
            self.get_logger().warning(f"dropped {SPEC_TOPIC}: {reason}")
            return
        if self._outside_workspace(ReferenceKind.TRAJECTORY, trajectory):
            return
        # Evaluate the chunk the next state needs now, not on the state's hot path.
        latest = self.policy.latest_stamp()
        try:
            trajectory.sample(trajectory.start_time if latest is None else latest * 1e-9)
        except Exception as exc:  # noqa: BLE001 - a bad spec must not kill the node
            self.policy.drop("reference_spec", f"{SPEC_TOPIC}: cannot be sampled: {type(exc).__name__}: {exc}")
            self.get_logger().warning(f"dropped {self.policy.last_drop_reason}")
            return
        self._set_trajectory(trajectory, f"{len(trajectory)} samples from {SPEC_TOPIC} "
                                         f"({trajectory.spec['curve']})")

    def _set_trajectory(self, trajectory: Any, summary: str) -> None:
        # A table while a planner publishes reference_spec: the spec (the whole reference) will
        # follow; until it does, a state is held as for a missing reference (CommandPolicy).
        spec_expected = getattr(trajectory, "spec", None) is None and self.count_publishers(SPEC_TOPIC) > 0
        self._set_reference(ReferenceKind.TRAJECTORY, trajectory, summary, spec_expected)

    def _outside_workspace(self, kind: ReferenceKind, reference: Any) -> bool:
        """Drop (count as ``dropped_<kind>_workspace_bound``) a reference leaving the workspace."""
        reason = reference_points_problem(self.bounds, reference)
        if reason:
            self._drop_reference(kind, reason, key=f"{kind.value}_{WORKSPACE_BOUND}")
        return bool(reason)

    def _drop_reference(self, kind: ReferenceKind, reason: str, key: str = "") -> None:
        self.policy.drop(key or kind.value, f"{REFERENCE_TOPICS[kind]}: {reason}")
        self.get_logger().warning(f"dropped {REFERENCE_TOPICS[kind]}: {reason}")

    def _set_reference(self, kind: ReferenceKind, reference: Any, summary: str, spec_expected: bool = False) -> None:
        self.get_logger().info(f"received {REFERENCE_TOPICS[kind]}: {summary}")
        self._publish(self.policy.on_reference(kind, reference, spec_expected))

    def _on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        """The car was teleported (the simulator resets it on the same message): the strategy starts
        afresh (:meth:`CommandPolicy.on_initial_pose`, which refuses what the simulator refuses)."""
        p = msg.pose.pose
        q = p.orientation
        if self.policy.on_initial_pose(p.position.x, p.position.y, q.x, q.y, q.z, q.w):
            return
        self.get_logger().info(f"initialpose: strategy {self.strategy.name} reset "
                               f"(x={p.position.x:.3f}, y={p.position.y:.3f})")

    # -- states: decode, pair, policy, encode, publish ----------------------------------------------
    def _on_odom(self, data: bytes) -> None:
        msg = self.wire.decode_odom(data)
        if msg is None:
            self.policy.drop("malformed_odom", "odom: not a CDR nav_msgs/Odometry")
            return
        self._on_pair(msg.stamp_ns, self.pairing.add_odom(msg.stamp_ns, msg))

    def _on_joint_states(self, data: bytes) -> None:
        msg = self.wire.decode_joint_states(data)
        if msg is None:
            self.policy.drop("malformed_joint_states", "joint_states: not a CDR sensor_msgs/JointState")
            return
        key, why = self.wire.hitch_problem(msg)   # towing: hitch_1..hitch_N, finite, and no more
        if key:
            self.policy.drop(key, f"joint_states at {msg.stamp_ns} ns: {why}")
            return
        self._on_pair(msg.stamp_ns, self.pairing.add_joint_states(msg.stamp_ns, msg))

    def _on_pair(self, stamp: int, pair: tuple[OdomPose, JointStateFields] | None) -> None:
        if pair is None:
            return
        self._publish(self.policy.on_state(stamp, pair))
        if self.mode != LOCKSTEP:
            # Realtime: the newest state is kept for run_realtime; halves of older states can
            # never be useful (dropped, not counted: superseded, not lost).
            self.pairing.forget_before(stamp)

    def answer_latest(self) -> None:
        """Realtime: answer the newest paired state, once."""
        self._publish(self.policy.answer_latest())

    def _publish(self, cmd: Command | None) -> None:
        """Publish ``cmd`` on ``drive_cmd`` (serialized once; a re-sent answer reuses its bytes)."""
        if cmd is None:
            return
        if cmd is not self._sent:
            self._sent_wire = self.wire.encode_command(cmd.stamp_ns, cmd.drive_velocity, cmd.steering_rate)
            self._sent = cmd
        self.cmd_pub.publish(self._sent_wire)

    def _log(self, level: str, text: str) -> None:
        """The policy's notes in the node's log (one call site per severity, as rclpy requires)."""
        if level == "warning":
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    # -- timers -----------------------------------------------------------------------------------
    def _housekeeping(self) -> None:
        """Lockstep: answer a held state with a zero command once the reference wait is over."""
        self._publish(self.policy.on_tick())

    def _on_control_tick(self) -> None:
        """Realtime (every ``REALTIME_SERVICE_PERIOD`` of wall time): a zero command when no state
        came within ``state_timeout`` of the node's clock (sim time); none before the first state
        (the simulator's watchdog holds the car; a realtime simulator starting its clock takes the
        first command as the answer to its first state)."""
        self._publish(self.policy.on_tick(self.get_clock().now().nanoseconds))

    def publish_diagnostics(self) -> None:
        try:
            self.diag_pub.publish(controller_diagnostics(self.policy, REFERENCE_TOPICS[self.policy.kind], self.mode,
                                                         self.last_switch, self.unavailable))
        except Exception as exc:  # noqa: BLE001
            self.policy.last_error = f"diagnostics: {type(exc).__name__}: {exc}"


def run_realtime(node: ControllerNode, executor, poller: SubscriptionPoller,
                 running: Callable[[], bool] = rclpy.ok) -> None:
    """Realtime: answer states as they come, at any rate.

    The poller waits on ``odom`` and ``joint_states`` alone and takes every message that has
    arrived (both topics drained, so a backlog never leaves them out of step, which kept a
    restarted controller from pairing any state); then the newest paired state is answered, once.
    Every ``REALTIME_SERVICE_PERIOD`` the executor serves the rest (``/clock`` for the node
    clock, references, parameters, diagnostics) and the stale-state check runs.
    """
    spin_answering(executor, poller, node.answer_latest, node._on_control_tick, running, REALTIME_SERVICE_PERIOD)


def main(argv: list[str] | None = None) -> int:
    # SIGINT and SIGTERM only ask to stop (rclpy's own handler would invalidate the context at
    # once): the loop ends, then the commands still in flight are acknowledged before the node goes,
    # so a recorder behind the loop still gets the last ones.
    node, code = create_node("controller", ControllerNode, argv, lambda: f"{__doc__}\n{describe_parameters()}",
                             signal_handler_options=SignalHandlerOptions.NO)
    if node is None:
        return code
    stop_requested = stop_on_signals()

    def running() -> bool:
        return not stop_requested() and rclpy.ok()

    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    poller = SubscriptionPoller(node, [node.odom_sub, node.js_sub], executor)
    freeze_heap()
    try:
        if node.mode == LOCKSTEP:
            spin_lockstep(executor, poller, running)
        else:
            run_realtime(node, executor, poller, running)
        if rclpy.ok():
            wait_for_acks([node.cmd_pub])
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - never die silently
        print(f"controller: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    finally:
        poller.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
