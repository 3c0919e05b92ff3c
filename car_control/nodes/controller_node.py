"""Controller node (executable ``controller``): runs one registered strategy on the simulator's state.

A thin ROS shell around :meth:`car_control.strategies.base.Strategy.safe_command`: it pairs
``odom`` and ``joint_states`` by header stamp (exact integer nanoseconds), takes the reference its
strategy needs, and answers each state on ``drive_cmd`` with ``(v1, v2)`` stamped like the state
(the message of :func:`car_common.ros.messages.make_drive_cmd`, serialized by :mod:`car_common.ros.state_wire`); the law is evaluated at ``t = stamp_ns * 1e-9`` s
(absolute sim time), exactly as the headless runner does.

Parameters (``--ros-args -p name:=value`` or ``--params-file config/strategies/<name>.yaml``):

=====================  ======================  ==================================================
name                   default                 meaning / valid range
=====================  ======================  ==================================================
strategy               approximate_linearization  one of the registered strategies
                                               (``car_control.strategies.strategy_names()``)
``<strategy>.<gain>``  the chapter's values    every gain of EVERY registered strategy, from its
                                               ``Gains`` dataclass (description and range in the
                                               parameter descriptor), e.g.
                                               ``approximate_linearization.lambda1``
wheelbase              1.0                     m, > 0
mode                   lockstep                lockstep | realtime (start-up only)
control_period         0.001                   s, in [1e-5, 1]: realtime command timer (start-up only)
reference_timeout      1.0                     s, > 0: see "references" below
state_timeout          0.5                     s, > 0: realtime only, a state older than this
                                               (node clock) is stale
max_speed              50.0                    m/s, in (0, 1e3]: input guard, |v1| of a command
max_steering_rate      100.0                   rad/s, in (0, 1e4]: input guard, |v2| of a command
max_steering_angle     1.57                    rad, in (0, pi/2): input guard, |phi| of a state
workspace              1000.0                  m, in (0, 1e7]: input guard, |x|, |y| of a state,
                                               a reference point or an initialpose
                                               (the four bounds: start-up only, see "Guards")
use_sim_time           (rclpy)                 true in simulation
=====================  ======================  ==================================================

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
``SampledTrajectory`` / ``reference_builder.path_from_points`` / ``Goal`` exactly as the headless builder makes
them, see :mod:`car_control.reference_messages`), and ``reference_spec`` (std_msgs/String, latched): a
planner's description of its trajectory, from which the controller builds the same lazy
``CurveTrajectory`` the headless runner samples (O(1), bounded memory); it replaces a trajectory
received before, and the planner's head of the table on ``reference_trajectory`` is then ignored.
A trajectory from another publisher (no spec, or not the head of the spec in use) is interpolated
as received. Publishes ``drive_cmd`` (reliable, depth 100) and
``/diagnostics`` (status ``controller``, 2 Hz wall time and at every switch).

Stepping:

- ``lockstep``: one strategy call per new state stamp. A state whose stamp equals the last answered
  one (the simulator re-publishes while it waits) gets the cached command again without calling the
  strategy (strategies have internal state). A stamp lower than the last one means a new run: the
  strategy is reset (counted as ``stamp_regressions``).
- ``realtime``: states are answered as they come: every message that has arrived is taken, then
  the newest paired state is answered (one strategy call per new state; after a backlog the older
  states are skipped). A state older than ``state_timeout`` (node clock, i.e. sim time; checked
  every 10 ms of wall time): a zero command stamped with the node's time; no state yet: nothing.

References: a missing reference gives a zero command (v1 = 0, v2 = 0). In lockstep the first state
without a reference is held (not answered) for up to ``reference_timeout`` WALL seconds, so a
latched reference arriving a moment after the simulator's first state does not change the run
(deterministic start); after that, zero commands. Our planner publishes a trajectory as its
``reference_spec`` (the whole reference, rebuilt exactly as headless builds it) plus a bounded head
on ``reference_trajectory`` (:mod:`car_control.reference_messages`); while only the head has
arrived and a ``reference_spec`` publisher is on the graph, a state is held the same way, so no
state is answered from the head (whose end may lie before the state's time); after
``reference_timeout`` the head is used (``answered_from_head``). A trajectory is stale once
``t > end + reference_timeout``: zero command. Malformed references (empty, non-finite,
non-monotonic times) are dropped and counted, the previous one stays in use.

Guards (the input guard, design.md "Time and stepping", bounds of :mod:`car_common.bounds`):

- a malformed or non-finite state (``dropped_state``) and a state beyond the bounds (outside the
  workspace, |phi| > max_steering_angle: ``dropped_state_<reason>``) is dropped, counted, named in
  ``last_drop_reason``, answered with a zero command (``zero_refused_state``; lockstep never
  deadlocks) and the strategy is reset, so the next sane state is answered exactly as a fresh
  strategy answers it: a refused state can never poison a law's internal state;
- a reference with a point outside the workspace is dropped (``dropped_<kind>_workspace_bound``),
  the previous one stays in use;
- a command beyond max_speed / max_steering_rate is saturated (clipped to the bound) in
  :meth:`Strategy.safe_command`, the same function the headless runner uses (so ROS stays bit-equal
  to headless), counted as ``saturated_commands`` / ``saturated_<bound>`` with ``last_saturation``;
- a strategy that raises or returns a non-finite value gives a zero command (reported).
Nothing this node publishes is non-finite or beyond its bounds. Set the same bounds on the
simulator, which drops (not clips) commands beyond its own.

``initialpose`` (geometry_msgs/PoseWithCovarianceStamped, the simulator's teleport): the strategy
is reset (``initialpose_resets``) and the next state is answered anew, not with the command cached
for the old pose; a pose the simulator refuses (non-finite, outside the workspace) is refused here
too (``dropped_initialpose_<reason>``).

Late join and restart (defined behaviour): a controller that starts while a run is under way, or
restarts after a crash, has a fresh strategy; it answers the first state it receives (in lockstep
the simulator re-publishes the state it waits on every ``republish_period``) as soon as it holds
the latched reference, tracking the reference AT THE CURRENT SIM TIME ``t = stamp_ns * 1e-9``: the
reference is indexed by absolute sim time, so the car is asked to be where the reference is now,
not where it was when the run began. A law started far from its reference (or with a compensator
that must catch up) may ask for more than the car can do: those first commands are saturated at
the bounds and reported (``saturated_*``, a warning in the log at the first one); the law's own
convergence then takes over. Nothing is replayed from sim time 0.
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from collections import Counter
from typing import Any, Mapping

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory

from car_common.bounds import WORKSPACE_BOUND, Bounds, pose_problem, reference_points_problem, state_problem
from car_control import strategies as registry
from car_control.reference_messages import (SPEC_TOPIC, is_head_of, msg_to_goal, msg_to_path, msg_to_trajectory,
                                            spec_to_trajectory)
from car_control.reference_types import ReferenceKind
from car_control.strategies.base import Strategy, describe_range, validate_gains
from car_common.ros.startup import create_node, freeze_heap
from car_common.frames import quaternion_to_yaw
from car_common.ros.params import Param, bound_params, bounds_from, check_value, coerce, one_of, positive
from car_common.ros.qos import LATCHED, STATE_QOS, STREAM_QOS
from car_common.ros.loops import SubscriptionPoller, spin_answering, spin_lockstep
from car_common.ros.codecs import (DRIVE, STEERING, JointStateEncoder, JointStateFields, OdomPose, decode_joint_state,
                                  decode_odom, state_from_fields)

LOCKSTEP, REALTIME = "lockstep", "realtime"
MODES = (LOCKSTEP, REALTIME)
DEFAULT_STRATEGY = "approximate_linearization"
PAIR_BUFFER = 16            # unmatched odom / joint_states kept, per topic
REALTIME_PAIR_BUFFER = 100  # realtime: a whole queue (STATE_QOS depth), so a backlog drained one topic
                            # after the other still pairs
REALTIME_SERVICE_PERIOD = 0.01  # s of wall time: realtime executor pass (node clock, references, ...)
STAMP_RESTART_NS = 1_000_000_000  # realtime: a state this much older than the newest is a new run
DIAGNOSTICS_PERIOD = 0.5    # s of wall time
HOUSEKEEPING_PERIOD = 0.05  # s of wall time (expiry of a held lockstep state)

REFERENCE_TOPICS = {ReferenceKind.TRAJECTORY: "reference_trajectory", ReferenceKind.PATH: "reference_path",
                    ReferenceKind.GOAL: "goal_pose"}

PARAMETERS = [
    Param("strategy", DEFAULT_STRATEGY, "Control law, by registry name.", "a registered strategy",
          None, read_only=False),
    Param("wheelbase", 1.0, "Wheelbase l of the car, m.", "finite, > 0 m", positive, read_only=False),
    Param("mode", LOCKSTEP, "lockstep: answer every state; realtime: a timer at the control rate.",
          "one of " + ", ".join(MODES), one_of(*MODES), read_only=True),
    Param("control_period", 0.001, "Realtime command period (node clock), s.", "in [1e-5, 1] s",
          lambda x: isinstance(x, float) and 1e-5 <= x <= 1.0, read_only=True),
    Param("reference_timeout", 1.0, "Missing reference: lockstep wait (wall s); trajectory stale after its end + this (sim s).",
          "finite, > 0 s", positive, read_only=False),
    Param("state_timeout", 0.5, "Realtime: a state older than this (node clock) is stale, s.", "finite, > 0 s",
          positive, read_only=False),
    *bound_params(read_only=True),
]


# --------------------------------------------------------------------------- registry & gains
def discover_strategies() -> tuple[dict[str, type[Strategy]], dict[str, str]]:
    """``(available, unavailable)``: classes by name, and the import error of those that failed."""
    available: dict[str, type[Strategy]] = {}
    unavailable: dict[str, str] = {}
    for name in registry.strategy_names():
        try:
            available[name] = registry.strategy_class(name)
        except Exception as exc:  # noqa: BLE001 - one broken module must not stop the others
            unavailable[name] = f"{type(exc).__name__}: {exc}"
    return available, unavailable


def gain_default(f: dataclasses.Field) -> Any:
    """The ROS parameter value of a gain's default (float, int, str or list of floats)."""
    meta = f.metadata
    if meta.get("kind") == "choice":
        return str(f.default)
    if isinstance(f.default, tuple):
        return [float(v) for v in f.default]
    if meta.get("integer"):
        return int(f.default)
    return float(f.default)


def gain_descriptor(strategy: str, f: dataclasses.Field) -> ParameterDescriptor:
    meta = f.metadata
    valid = describe_range(meta) if meta else "any"
    doc = meta.get("doc", "") if meta else ""
    return ParameterDescriptor(description=f"{strategy}: {doc}. Valid: {valid}.", additional_constraints=valid,
                               dynamic_typing=True)


def ros_value(value: Any) -> Any:
    """A parameter value as plain Python (arrays -> lists)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    try:
        return list(value)
    except TypeError:
        return value


def check_strategy_name(name: Any, available: Mapping[str, Any], unavailable: Mapping[str, str]) -> None:
    if name in available:
        return
    if name in unavailable:
        raise ValueError(f"parameter 'strategy': {name!r} is unavailable ({unavailable[name]}); "
                         f"available strategies: {', '.join(available) or '(none)'}")
    raise ValueError(f"parameter 'strategy': unknown strategy {name!r}; known strategies: "
                     f"{', '.join(available) or '(none)'}")


def strategy_params_yaml(name: str, node_name: str = "controller") -> str:
    """The text of ``config/strategies/<name>.yaml``: the strategy and its default gains."""
    cls = registry.strategy_class(name)
    lines = [f"# Strategy {name}: the chapter's default gains ({cls.__module__}).",
             f"# Use: controller --ros-args --params-file config/strategies/{name}.yaml",
             f"{node_name}:", "  ros__parameters:", f"    strategy: {name}"]
    for f in dataclasses.fields(cls.Gains):
        value = gain_default(f)
        doc = f.metadata.get("doc", "")
        lines.append(f"    {name}.{f.name}: {json.dumps(value)}  # {doc}; {describe_range(f.metadata)}")
    return "\n".join(lines) + "\n"


def write_strategy_params_files(directory: str | None = None) -> list[str]:
    """(Re)write ``config/strategies/<name>.yaml`` for every registered strategy; returns the paths.

    ``python -c "from car_control.nodes.controller_node import write_strategy_params_files as w; w()"``
    """
    from pathlib import Path

    folder = Path(directory) if directory else Path(__file__).resolve().parent.parent / "config" / "strategies"
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in registry.strategy_names():
        path = folder / f"{name}.yaml"
        path.write_text(strategy_params_yaml(name), encoding="utf-8")
        paths.append(str(path))
    return paths


def describe_parameters() -> str:
    """Every parameter of the node with its default and valid range (for ``--help``)."""
    lines = ["Parameters (--ros-args -p name:=value):"]
    for p in PARAMETERS:
        lines.append(f"  {p.name:40s} default {p.default!r}: {p.description} Valid: {p.valid}.")
    available, unavailable = discover_strategies()
    for name, cls in available.items():
        try:
            kind = ReferenceKind(cls(1.0).reference_kind).value + " reference with the default gains"
        except Exception as exc:  # noqa: BLE001
            kind = f"cannot build: {exc}"
        lines.append(f"  strategy {name} ({kind}):")
        for f in dataclasses.fields(cls.Gains):
            lines.append(f"    {name + '.' + f.name:38s} default {gain_default(f)!r}: {f.metadata.get('doc', '')}. "
                         f"Valid: {describe_range(f.metadata)}.")
    for name, reason in unavailable.items():
        lines.append(f"  strategy {name}: unavailable ({reason})")
    return "\n".join(lines)


def _yaml_scalar(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def controller_arguments(strategy: str, gains: Mapping[str, Any] | None = None, wheelbase: float = 1.0,
                         mode: str = LOCKSTEP, control_period: float = 0.001, reference_timeout: float = 1.0,
                         use_sim_time: bool = True) -> list[str]:
    """The ``--ros-args`` list (``-p name:=value`` pairs) starting the controller with these values."""
    args = ["-p", f"strategy:={strategy}", "-p", f"wheelbase:={float(wheelbase)!r}", "-p", f"mode:={mode}",
            "-p", f"control_period:={float(control_period)!r}",
            "-p", f"reference_timeout:={float(reference_timeout)!r}",
            "-p", f"use_sim_time:={'true' if use_sim_time else 'false'}"]
    for g, value in (gains or {}).items():
        args += ["-p", f"{strategy}.{g}:={_yaml_scalar(value)}"]
    return args


# --------------------------------------------------------------------------- the node
class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__("controller")
        self.available, self.unavailable = discover_strategies()
        self.by_name = {p.name: p for p in PARAMETERS}
        from car_common.ros.params import descriptor  # the shared descriptor format

        for p in PARAMETERS:
            self.declare_parameter(p.name, p.default, descriptor(p))
        self.values = {p.name: coerce(p, self.get_parameter(p.name).value) for p in PARAMETERS}
        self.gain_owner: dict[str, tuple[str, str]] = {}
        self.gain_values: dict[str, dict[str, Any]] = {}
        for name, cls in self.available.items():
            self.gain_values[name] = {}
            for f in dataclasses.fields(cls.Gains):
                full = f"{name}.{f.name}"
                self.declare_parameter(full, gain_default(f), gain_descriptor(name, f))
                self.gain_owner[full] = (name, f.name)
                self.gain_values[name][f.name] = ros_value(self.get_parameter(full).value)
        self._check(self.values, self.gain_values, self.gain_values.keys())
        self.bounds = bounds_from(self.values)
        self.mode = self.values["mode"]
        self.strategy = self._make(self.values, self.gain_values)
        self.kind = ReferenceKind(self.strategy.reference_kind)

        # Hot-path state.
        self._odom_wait: dict[int, OdomPose] = {}
        self._js_wait: dict[int, JointStateFields] = {}
        self._last_stamp: int | None = None
        self._last_cmd: bytes | None = None     # serialized drive_cmd (car_common.ros.state_wire)
        self._cmd_wire = JointStateEncoder([DRIVE, STEERING], 0, 2)
        self._latest: tuple[int, OdomPose, JointStateFields] | None = None   # realtime
        self._held: tuple[int, OdomPose, JointStateFields] | None = None     # lockstep, waiting for a reference
        self._missing_since: float | None = None                       # wall time
        self._last_output = None
        self._first_state_ns: int | None = None   # stamp of the first state answered (late join)
        self.references: dict[ReferenceKind, Any] = {k: None for k in ReferenceKind}
        self._trajectory_end_s = math.inf
        self._spec_expected = False   # a planner's head is in use and its reference_spec is coming
        self.counts: Counter[str] = Counter()   # states, commands, resent, strategy_calls, ...
        self.zero_reasons: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()
        self.guard_counts: Counter[str] = Counter()
        self.saturations: Counter[str] = Counter()   # commands clipped to a bound, by bound
        self.last_saturation = ""
        self.last_drop_reason = ""
        self.last_guard = ""
        self.last_zero_reason = ""
        self.zero_now = ""    # why the latest answer was a zero command; "" when it came from the law
        self.last_error = ""
        self.last_switch = f"started with {self.strategy.name}"
        self._pending: tuple | None = None
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)

        self.cmd_pub = self.create_publisher(JointState, "drive_cmd", STREAM_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # Raw: the hot path reads stamp, pose and steering straight from the CDR (car_common.ros.state_wire).
        self.odom_sub = self.create_subscription(Odometry, "odom", self._on_odom, STATE_QOS, raw=True)
        self.js_sub = self.create_subscription(JointState, "joint_states", self._on_joint_states, STATE_QOS, raw=True)
        # The spec first (a planner's spec usually arrives before its head then). Raw: a big
        # trajectory is read with numpy views (reference_messages.trajectory_arrays_from_cdr), not
        # deserialized into Python point objects (seconds for 30k points).
        self.create_subscription(String, SPEC_TOPIC, self._on_spec, LATCHED)
        self.create_subscription(MultiDOFJointTrajectory, REFERENCE_TOPICS[ReferenceKind.TRAJECTORY],
                                 self._on_trajectory, LATCHED, raw=True)
        self.create_subscription(Path, REFERENCE_TOPICS[ReferenceKind.PATH], self._on_path, LATCHED)
        self.create_subscription(PoseStamped, REFERENCE_TOPICS[ReferenceKind.GOAL], self._on_goal, LATCHED)
        self.create_subscription(PoseWithCovarianceStamped, "initialpose", self._on_initial_pose, 10)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self.create_timer(DIAGNOSTICS_PERIOD, self.publish_diagnostics, clock=self._wall)
        if self.mode == LOCKSTEP:
            self.create_timer(HOUSEKEEPING_PERIOD, self._housekeeping, clock=self._wall)
        # realtime: main()'s loop (run_realtime) answers the latest state and runs _on_control_tick
        self.get_logger().info(f"controller: strategy {self.strategy.name} ({self.kind.value} "
                               f"reference), mode {self.mode}, wheelbase {self.values['wheelbase']} m")
        if self.unavailable:
            self.get_logger().warning("unavailable strategies: " + "; ".join(
                f"{k}: {v}" for k, v in self.unavailable.items()))

    # -- parameters -----------------------------------------------------------------------------
    def _check(self, values: Mapping[str, Any], gains: Mapping[str, Mapping[str, Any]], strategies) -> None:
        for p in PARAMETERS:
            if p.name == "strategy":
                check_strategy_name(values["strategy"], self.available, self.unavailable)
                continue
            problem = check_value(p, values[p.name])
            if problem:
                raise ValueError(problem)
        for name in strategies:
            validate_gains(name, self.available[name].Gains, gains[name])

    def _make(self, values: Mapping[str, Any], gains: Mapping[str, Mapping[str, Any]]) -> Strategy:
        name = values["strategy"]
        return registry.make_strategy(name, values["wheelbase"], gains[name])

    def _on_set_parameters(self, params) -> SetParametersResult:
        try:
            values = dict(self.values)
            gains = {k: dict(v) for k, v in self.gain_values.items()}
            changed: set[str] = set()
            touched: set[str] = set()
            for param in params:
                if param.name in self.by_name:
                    p = self.by_name[param.name]
                    if p.read_only:
                        return SetParametersResult(successful=False,
                                                   reason=f"parameter '{p.name}' can only be set at start-up")
                    values[p.name] = coerce(p, ros_value(param.value))
                    changed.add(p.name)
                elif param.name in self.gain_owner:
                    strategy, g = self.gain_owner[param.name]
                    gains[strategy][g] = ros_value(param.value)
                    touched.add(strategy)
            if not changed and not touched:
                return SetParametersResult(successful=True)
            self._check(values, gains, touched)
            rebuild = bool(changed & {"strategy", "wheelbase"}) or values["strategy"] in touched
            new = self._make(values, gains) if rebuild else None
            what = ", ".join(sorted(changed | {f"{s}.*" for s in touched}))
            self._pending = (values, gains, new, what)
            return SetParametersResult(successful=True)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        except Exception as exc:  # noqa: BLE001 - never crash in a callback
            return SetParametersResult(successful=False, reason=f"{type(exc).__name__}: {exc}")

    def _after_set_parameters(self, params) -> None:
        if self._pending is None:
            return
        values, gains, new, what = self._pending
        self._pending = None
        self.values, self.gain_values = values, gains
        if new is not None:
            old = self.strategy.name
            # A re-published state already answered keeps its cached command; the next new state is
            # the new strategy's first.
            self.strategy, self.kind = new, ReferenceKind(new.reference_kind)
            self._missing_since = None
            t = "" if self._latest_stamp() is None else f" at t={self._latest_stamp() * 1e-9:.6f} s"
            self.last_switch = f"{old} -> {new.name}{t} (set {what})"
            self.counts["switches"] += 1
            self.get_logger().info(f"strategy switch: {self.last_switch}; gains {dataclasses.asdict(new.gains)}")
            self.publish_diagnostics()
            held, self._held = self._held, None
            if held is not None and held[0] != self._last_stamp:
                self._publish(self._answer(*held, allow_hold=True))

    def _latest_stamp(self) -> int | None:
        if self._latest is not None:
            return self._latest[0]
        return self._last_stamp

    # -- references -----------------------------------------------------------------------------
    def _on_trajectory(self, msg: bytes) -> None:
        trajectory, reason = msg_to_trajectory(msg)
        if trajectory is None:
            return self._drop_reference(ReferenceKind.TRAJECTORY, reason)
        if self._outside_workspace(ReferenceKind.TRAJECTORY, trajectory):
            return
        if is_head_of(trajectory, self.references[ReferenceKind.TRAJECTORY]):
            # The head the planner sent beside the spec in use: the spec's object already holds it.
            self.counts["received_trajectory_head"] += 1
            return
        self._set_trajectory(trajectory, f"{len(trajectory)} samples")

    def _on_spec(self, msg: String) -> None:
        """A planner's ``reference_spec``: build the lazy trajectory it describes (O(1)), the
        object the headless runner samples; it replaces any trajectory received before."""
        trajectory, reason = spec_to_trajectory(msg.data)
        if trajectory is None:
            self.dropped["reference_spec"] += 1
            self.last_drop_reason = f"{SPEC_TOPIC}: {reason}"
            self.get_logger().warning(f"dropped {SPEC_TOPIC}: {reason}")
            return
        if self._outside_workspace(ReferenceKind.TRAJECTORY, trajectory):
            return
        # Evaluate the chunk the next state needs now, not on the state's hot path.
        latest = self._latest_stamp()
        try:
            trajectory.sample(trajectory.start_time if latest is None else latest * 1e-9)
        except Exception as exc:  # noqa: BLE001 - a bad spec must not kill the node
            self.dropped["reference_spec"] += 1
            self.last_drop_reason = f"{SPEC_TOPIC}: cannot be sampled: {type(exc).__name__}: {exc}"
            self.get_logger().warning(f"dropped {self.last_drop_reason}")
            return
        self._set_trajectory(trajectory, f"{len(trajectory)} samples from {SPEC_TOPIC} "
                                         f"({trajectory.spec['curve']})")

    def _set_trajectory(self, trajectory: Any, summary: str) -> None:
        # A table while a planner publishes reference_spec: the spec (the whole reference) will
        # follow; until it does, a state is held as for a missing reference (see _answer).
        self._spec_expected = getattr(trajectory, "spec", None) is None and self.count_publishers(SPEC_TOPIC) > 0
        self._trajectory_end_s = trajectory.end_time_ns * 1e-9
        self._set_reference(ReferenceKind.TRAJECTORY, trajectory, summary)

    def _on_path(self, msg: Path) -> None:
        path, reason = msg_to_path(msg)
        if path is None:
            return self._drop_reference(ReferenceKind.PATH, reason)
        if self._outside_workspace(ReferenceKind.PATH, path):
            return
        self._set_reference(ReferenceKind.PATH, path, f"{len(msg.poses)} points")

    def _on_goal(self, msg: PoseStamped) -> None:
        goal, reason = msg_to_goal(msg)
        if goal is None:
            return self._drop_reference(ReferenceKind.GOAL, reason)
        if self._outside_workspace(ReferenceKind.GOAL, goal):
            return
        self._set_reference(ReferenceKind.GOAL, goal, f"({goal.x:g}, {goal.y:g}, {goal.theta:g})")

    def _outside_workspace(self, kind: ReferenceKind, reference: Any) -> bool:
        """Drop (count as ``dropped_<kind>_workspace_bound``) a reference leaving the workspace."""
        reason = reference_points_problem(self.bounds, reference)
        if reason:
            self._drop_reference(kind, reason, key=f"{kind.value}_{WORKSPACE_BOUND}")
        return bool(reason)

    def _drop_reference(self, kind: ReferenceKind, reason: str, key: str = "") -> None:
        self.dropped[key or kind.value] += 1
        self.last_drop_reason = f"{REFERENCE_TOPICS[kind]}: {reason}"
        self.get_logger().warning(f"dropped {REFERENCE_TOPICS[kind]}: {reason}")

    def _set_reference(self, kind: ReferenceKind, reference: Any, summary: str) -> None:
        self.references[kind] = reference
        self.counts[f"received_{kind.value}"] += 1
        self.get_logger().info(f"received {REFERENCE_TOPICS[kind]}: {summary}")
        if kind == self.kind:
            self._missing_since = None
            held, self._held = self._held, None
            if held is not None and held[0] != self._last_stamp:
                head_only = self._spec_expected and getattr(reference, "spec", None) is None
                self._publish(self._answer(*held, allow_hold=head_only))

    def _on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        """The car was teleported (the simulator resets it on the same message): reset the strategy,
        so its internal state (compensators, sampled gains) starts afresh from the new pose, and
        answer the next state anew (not with the command cached for the old pose). A pose the
        simulator refuses (non-finite, outside the workspace) is refused here too."""
        p = msg.pose.pose
        q = p.orientation
        values = (p.position.x, p.position.y, q.x, q.y, q.z, q.w)
        if not all(math.isfinite(v) for v in values) or q.x == q.y == q.z == q.w == 0.0:
            problem = "malformed"
        else:
            problem = pose_problem(self.bounds, p.position.x, p.position.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
        if problem:
            self.dropped[f"initialpose_{problem}"] += 1
            self.last_drop_reason = f"initialpose: {problem} (x={p.position.x:g}, y={p.position.y:g})"
            return
        self.strategy.reset()
        self._last_stamp = None
        self.counts["initialpose_resets"] += 1
        self.get_logger().info(f"initialpose: strategy {self.strategy.name} reset "
                               f"(x={p.position.x:.3f}, y={p.position.y:.3f})")

    # -- states -----------------------------------------------------------------------------------
    def _on_odom(self, data: bytes) -> None:
        msg = decode_odom(data)
        if msg is None:
            self.dropped["malformed_odom"] += 1
            self.last_drop_reason = "odom: not a CDR nav_msgs/Odometry"
            return
        stamp = msg.stamp_ns
        js = self._js_wait.pop(stamp, None)
        if js is None:
            wait = self._odom_wait
            wait[stamp] = msg
            if len(wait) > (PAIR_BUFFER if self.mode == LOCKSTEP else REALTIME_PAIR_BUFFER):
                del wait[next(iter(wait))]
                self.dropped["unpaired_odom"] += 1
            return
        self._on_state(stamp, msg, js)

    def _on_joint_states(self, data: bytes) -> None:
        msg = decode_joint_state(data)
        if msg is None:
            self.dropped["malformed_joint_states"] += 1
            self.last_drop_reason = "joint_states: not a CDR sensor_msgs/JointState"
            return
        stamp = msg.stamp_ns
        odom = self._odom_wait.pop(stamp, None)
        if odom is None:
            wait = self._js_wait
            wait[stamp] = msg
            if len(wait) > (PAIR_BUFFER if self.mode == LOCKSTEP else REALTIME_PAIR_BUFFER):
                del wait[next(iter(wait))]
                self.dropped["unpaired_joint_states"] += 1
            return
        self._on_state(stamp, odom, msg)

    def _on_state(self, stamp: int, odom: OdomPose, js: JointStateFields) -> None:
        self.counts["states"] += 1
        if self.mode != LOCKSTEP:
            # Realtime: keep the newest state; run_realtime answers it once every message that
            # had arrived is taken (after a backlog, only the newest state is worth an answer:
            # the simulator applies the latest command).
            if self._latest is None or stamp >= self._latest[0] or stamp < self._latest[0] - STAMP_RESTART_NS:
                self._latest = (stamp, odom, js)
            self._forget_unpaired_before(stamp)
            return
        if stamp == self._last_stamp:
            self.counts["resent"] += 1
            self.cmd_pub.publish(self._last_cmd)
            return
        self._publish(self._answer(stamp, odom, js, allow_hold=True))

    def _forget_unpaired_before(self, stamp: int) -> None:
        """Realtime: a state at ``stamp`` is paired, so halves of older states can never be
        useful; drop them (not counted: they were superseded, not lost)."""
        for wait in (self._odom_wait, self._js_wait):
            while wait and next(iter(wait)) < stamp:
                del wait[next(iter(wait))]

    def answer_latest(self) -> None:
        """Realtime: answer the newest paired state, once."""
        latest = self._latest
        if latest is not None and latest[0] != self._last_stamp:
            self._publish(self._answer(*latest, allow_hold=False))

    def _publish(self, cmd: bytes | None) -> None:
        if cmd is not None:
            self.cmd_pub.publish(cmd)
            self.counts["commands"] += 1

    def _zero(self, stamp: int, reason: str) -> bytes:
        self.zero_reasons[reason] += 1
        self.last_zero_reason = self.zero_now = reason
        cmd = self._cmd_wire.encode(stamp, (), (0.0, 0.0))
        self._last_stamp, self._last_cmd = stamp, cmd
        return cmd

    def _answer(self, stamp: int, odom: OdomPose, js: JointStateFields, allow_hold: bool) -> bytes | None:
        """The command answering the state at ``stamp`` (cached), or None while it is held."""
        if self._first_state_ns is None:
            self._first_state_ns = stamp
            self.get_logger().info(f"first state at sim t={stamp * 1e-9:.6f} s: tracking the reference at the "
                                   f"current sim time (see 'Late join and restart')")
        try:
            state, reason = state_from_fields(odom.x, odom.y, odom.qx, odom.qy, odom.qz, odom.qw,
                                              js.name, js.position)
            if state is None:
                self.dropped["state"] += 1
                self.last_drop_reason = f"state at {stamp} ns: {reason}"
                self.strategy.reset()
                return self._zero(stamp, "bad_state")
            problem = state_problem(self.bounds, *state)
            if problem:   # beyond the physical bounds: never handed to the law, which starts afresh
                self.dropped[f"state_{problem}"] += 1
                self.last_drop_reason = (f"state at {stamp} ns: {problem} (x={state[0]:g}, y={state[1]:g}, "
                                         f"phi={state[3]:g})")
                self.strategy.reset()
                return self._zero(stamp, "refused_state")
            if self._last_stamp is not None and stamp < self._last_stamp:
                self.counts["stamp_regressions"] += 1
                self.strategy.reset()
            strategy = self.strategy
            kind = self.kind
            reference = self.references[kind]
            t = stamp * 1e-9
            # A planner's bounded head without its spec yet (a spec publisher is on the graph): wait
            # for the spec as for a missing reference, so no state is answered from the head's end.
            head_only = self._spec_expected and reference is not None and getattr(reference, "spec", None) is None
            if reference is None or head_only:
                now = time.monotonic()
                if self._missing_since is None:
                    self._missing_since = now
                if allow_hold and now - self._missing_since < self.values["reference_timeout"]:
                    self._held = (stamp, odom, js)
                    return None
                if reference is None:
                    return self._zero(stamp, "no_reference")
                self.counts["answered_from_head"] += 1   # the wait is over: the table it has
            if kind is ReferenceKind.TRAJECTORY and t > self._trajectory_end_s + self.values["reference_timeout"]:
                return self._zero(stamp, "reference_stale")
            self.counts["strategy_calls"] += 1
            out = strategy.safe_command(t, state, reference, self.bounds)
            v1, v2 = out.drive_velocity, out.steering_rate
            if not (math.isfinite(v1) and math.isfinite(v2)):   # safe_command guarantees it; belt and braces
                return self._zero(stamp, "non_finite_command")
            self._last_output = out
            self.zero_now = ""
            if out.guard:
                for g in out.guard.split():
                    self.guard_counts[g] += 1
                self.last_guard = out.guard
            if out.saturated:
                self._count_saturation(stamp, out)
            cmd = self._cmd_wire.encode(stamp, (), (v1, v2))
            self._last_stamp, self._last_cmd = stamp, cmd
            return cmd
        except Exception as exc:  # noqa: BLE001 - a strategy error must not kill the node
            self.counts["strategy_errors"] += 1
            self.last_error = f"{type(exc).__name__}: {exc}"
            return self._zero(stamp, "strategy_error")

    def _count_saturation(self, stamp: int, out: Any) -> None:
        first = not self.saturations
        self.counts["saturated_commands"] += 1
        for what in out.saturated.split():
            self.saturations[what] += 1
        self.last_saturation = (f"t={stamp * 1e-9:.6f} s: {out.saturated} -> v1={out.drive_velocity:g} m/s, "
                                f"v2={out.steering_rate:g} rad/s")
        if first:
            self.get_logger().warning(f"command saturated at the bounds ({self.last_saturation}); counted on "
                                      f"/diagnostics as saturated_<bound>")

    # -- timers -----------------------------------------------------------------------------------
    def _housekeeping(self) -> None:
        """Lockstep: answer a held state with a zero command once the reference wait is over."""
        held = self._held
        if held is None or self._missing_since is None:
            return
        if time.monotonic() - self._missing_since >= self.values["reference_timeout"]:
            self._held = None
            if held[0] != self._last_stamp:
                self._publish(self._answer(*held, allow_hold=False))

    def _on_control_tick(self) -> None:
        """Realtime (every ``REALTIME_SERVICE_PERIOD`` of wall time): a zero command when no state
        came within ``state_timeout`` of the node's clock (sim time). Before the first state
        nothing is sent: there is nothing to answer (the simulator's watchdog holds the car), and
        a realtime simulator starting its clock takes the first command as the answer to its
        first state."""
        now = self.get_clock().now().nanoseconds
        latest = self._latest
        if latest is None:
            return
        if now - latest[0] > self.values["state_timeout"] * 1e9:
            self.zero_reasons["stale_state"] += 1
            self.last_zero_reason = self.zero_now = "stale_state"
            self._publish(self._cmd_wire.encode(now, (), (0.0, 0.0)))
            return
        if latest[0] != self._last_stamp:  # a state the callback did not answer (held before)
            self._publish(self._answer(*latest, allow_hold=False))

    # -- diagnostics ------------------------------------------------------------------------------
    def _reference_status(self) -> tuple[str, int]:
        kind = self.kind
        if self.references[kind] is None:
            waited = 0.0 if self._missing_since is None else time.monotonic() - self._missing_since
            late = waited >= self.values["reference_timeout"]
            return (f"missing {REFERENCE_TOPICS[kind]}" + (f" for {waited:.1f} s" if late else ""),
                    DiagnosticStatus.ERROR if late else DiagnosticStatus.WARN)
        if self.zero_now == "reference_stale":
            return f"stale (trajectory ended at {self._trajectory_end_s:.3f} s)", DiagnosticStatus.WARN
        return "ok", DiagnosticStatus.OK

    def publish_diagnostics(self) -> None:
        try:
            ref_text, level = self._reference_status()
            if self.zero_now and level == DiagnosticStatus.OK:
                level = DiagnosticStatus.WARN
            if self.zero_now == "strategy_error":
                level = DiagnosticStatus.ERROR
            status = DiagnosticStatus(name="controller", hardware_id="car_like_robot", level=level)
            status.message = f"{self.strategy.name}: reference {ref_text}" + (
                f"; zero command: {self.zero_now}" if self.zero_now else "")
            kv: dict[str, str] = {
                "strategy": self.strategy.name,
                "reference_kind": self.kind.value,
                "reference": ref_text,
                "mode": self.mode,
                "last_switch": self.last_switch,
                "switches": str(self.counts["switches"]),
                "states": str(self.counts["states"]),
                "commands": str(self.counts["commands"]),
                "resent": str(self.counts["resent"]),
                "strategy_calls": str(self.counts["strategy_calls"]),
                "strategy_errors": str(self.counts["strategy_errors"]),
                "stamp_regressions": str(self.counts["stamp_regressions"]),
                "zero_commands": str(sum(self.zero_reasons.values())),
                "dropped": str(sum(self.dropped.values())),
                "last_drop_reason": self.last_drop_reason,
                "last_zero_reason": self.last_zero_reason,
                "last_error": self.last_error,
                "guards": str(sum(self.guard_counts.values())),
                "last_guard": self.last_guard,
                "saturated_commands": str(self.counts["saturated_commands"]),
                "last_saturation": self.last_saturation,
                "initialpose_resets": str(self.counts["initialpose_resets"]),
                "first_state_time": "" if self._first_state_ns is None else f"{self._first_state_ns * 1e-9:.9f}",
                "bounds": (f"|v1| <= {self.bounds.max_speed:g} m/s, |v2| <= {self.bounds.max_steering_rate:g} rad/s, "
                           f"|phi| <= {self.bounds.max_steering_angle:g} rad, |x|, |y| <= {self.bounds.workspace:g} m"),
                "unavailable_strategies": ", ".join(self.unavailable),
            }
            kv.update({f"zero_{k}": str(v) for k, v in sorted(self.zero_reasons.items())})
            kv.update({f"dropped_{k}": str(v) for k, v in sorted(self.dropped.items())})
            kv.update({f"guard_{k}": str(v) for k, v in sorted(self.guard_counts.items())})
            kv.update({f"saturated_{k}": str(v) for k, v in sorted(self.saturations.items())})
            if self._last_output is not None:
                kv["v1"] = f"{self._last_output.drive_velocity:.9g}"
                kv["v2"] = f"{self._last_output.steering_rate:.9g}"
                for k, v in self._last_output.diagnostics.items():
                    kv[f"diag.{k}"] = v if isinstance(v, str) else f"{v:.9g}"
            status.values = [KeyValue(key=k, value=v) for k, v in kv.items()]
            msg = DiagnosticArray(status=[status])
            stamp = self._latest_stamp()
            if stamp is not None:
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            self.diag_pub.publish(msg)
        except Exception as exc:  # noqa: BLE001
            self.last_error = f"diagnostics: {type(exc).__name__}: {exc}"


def run_realtime(node: ControllerNode, executor, poller: SubscriptionPoller) -> None:
    """Realtime: answer states as they come, at any rate.

    The poller waits on ``odom`` and ``joint_states`` alone and takes every message that has
    arrived (both topics drained, so a backlog never leaves them out of step, which kept a
    restarted controller from pairing any state); then the newest paired state is answered, once.
    Every ``REALTIME_SERVICE_PERIOD`` the executor serves the rest (``/clock`` for the node
    clock, references, parameters, diagnostics) and the stale-state check runs.
    """
    spin_answering(executor, poller, node.answer_latest, node._on_control_tick, rclpy.ok, REALTIME_SERVICE_PERIOD)


def main(argv: list[str] | None = None) -> int:
    node, code = create_node("controller", ControllerNode, argv, lambda: f"{__doc__}\n{describe_parameters()}")
    if node is None:
        return code
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    poller = SubscriptionPoller(node, [node.odom_sub, node.js_sub], executor)
    freeze_heap()
    try:
        if node.mode == LOCKSTEP:
            spin_lockstep(executor, poller, rclpy.ok)
        else:
            run_realtime(node, executor, poller)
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
