"""Reference planner node (executable ``planner``): builds the reference of a run and publishes it latched.

A thin ROS shell around the table of reference kinds: it builds the reference with
:func:`car_control.reference.kinds.build_from_request` (the call the headless runner makes, through
``build_reference``), so ROS and headless runs follow identical references, and publishes what the
kind's row of :data:`car_control.nodes.reference_wire.REFERENCE_WIRE` packs.

Parameters (``--ros-args -p name:=value``; every one may be changed at run time, a change that is
accepted rebuilds and republishes the reference):

==================  =====================  =====================================================
name                default                meaning / valid range
==================  =====================  =====================================================
reference_kind      ``trajectory``         trajectory | path | goal
curve               ``sinusoid``           one of ``car_control.curves.curve_names()``
                                           (trajectory and path)
curve_params        ``""``                 the curve's parameters as a YAML/JSON mapping in ONE
                                           string, e.g. ``{amplitude: 1.0, angular_frequency: 3.14}``;
                                           empty = the curve's defaults. On a command line quote
                                           it so the ROS argument parser keeps it a string:
                                           ``-p 'curve_params:="{amplitude: 1.0}"'``
                                           (:func:`planner_arguments` does this)
start_time          ``0.0``                s, >= 0: sim time at which the curve's time is 0
                                           (trajectory)
duration            ``10.0``               s, > 0: the run's length; the trajectory covers sim
                                           time [start_time, duration] (at least one period), a
                                           path the curve over [0, duration]
sample_period       ``0.001``              s, in [1e-6, 1]: trajectory sample spacing (the
                                           controller samples this table; default = the control
                                           period). At most 1,000,000 samples.
direction           ``forward``            forward | backward (the sign of v in (21))
goal                ``[0.0, 0.0, 0.0]``    [x m, y m, theta rad], finite, within the workspace
                                           (|x|, |y| <= 1000 m, car_common.bounds) (goal)
wheelbase           ``1.0``                m, > 0
==================  =====================  =====================================================

Topics (all latched: reliable, TRANSIENT_LOCAL, depth 1; formats in
:mod:`car_control.nodes.reference_wire` and :mod:`car_control.reference.spec`):

- ``reference_kind: trajectory`` -> ``reference_spec`` (std_msgs/String: JSON, the curve and the
  arguments of ``build_reference``, from which the controller builds the very object the headless
  runner samples), then ``reference_trajectory`` (trajectory_msgs/MultiDOFJointTrajectory, stamped
  with the start time) holding the table's first ``HEAD_SAMPLES`` (2000) nodes, exact. Both are
  bounded, so start-up time and memory do not depend on ``duration`` (the table itself is lazy,
  :class:`car_control.reference.curve_trajectory.CurveTrajectory`);
- ``path`` -> ``reference_path`` (nav_msgs/Path, the curve's points, stamped with ``start_time``);
- ``goal`` -> ``goal_pose`` (geometry_msgs/PoseStamped, stamped with ``start_time``).

Only the topic of the current kind is published; after a change of kind the other topics keep
their last latched message (a controller reads only the topic its strategy needs).
``/diagnostics`` (diagnostic_msgs/DiagnosticArray, status ``planner``) at 1 Hz of wall time and
after every (re)publication: kind, curve, parameters, number of samples, last refusal.

ROS 2's ``set_parameters`` service applies a list one parameter at a time, each checked against
the others' current values; parameters that only make sense together (``curve`` with its
``curve_params``) are changed with ``set_parameters_atomically``, which checks them as one request.

Bad values are refused with a message naming the parameter and its valid range: at start-up the
node logs it and exits with code 2; at run time ``set_parameters`` answers ``successful=False``
with that reason and the previous reference stays published.
"""
from __future__ import annotations

import json
import math
import sys
import time
from typing import Any, Mapping, Sequence

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from car_common import contract
from car_common.bounds import DEFAULT_BOUNDS, pose_problem
from car_common.ros.qos import LATCHED
from car_common.ros.startup import create_node
from car_common.ros.legacy_params import Param, check_value, coerce, finite_list, one_of, positive
from car_control.nodes.reference_wire import REFERENCE_WIRE
from car_control.reference.builder import DIRECTIONS, ReferenceRequest
from car_control.reference.kinds import KIND_NAMES, REFERENCE_KINDS, ReferenceKind, build_from_request

MAX_TRAJECTORY_SAMPLES = 1_000_000

SPIN_PERIOD = 0.02  # s between executor wake-ups (see main)


def _curve_names() -> list[str]:
    from car_control.curves import curve_names

    return curve_names()


def parse_curve_params(text: Any) -> dict[str, Any]:
    """The curve parameters from the ``curve_params`` string (YAML or JSON mapping; '' = {})."""
    if not isinstance(text, str):
        raise ValueError(f"parameter 'curve_params' must be a YAML/JSON mapping in a string, got {text!r}")
    if not text.strip():
        return {}
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"parameter 'curve_params' must be a YAML/JSON mapping, got {text!r} ({exc})") from None
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ValueError(f"parameter 'curve_params' must be a mapping name -> value, got {text!r}")
    return value


def _start_time_ok(x: Any) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x >= 0


def _sample_period_ok(x: Any) -> bool:
    return isinstance(x, float) and 1e-6 <= x <= 1.0


def _curve_ok(x: Any) -> bool:
    return isinstance(x, str) and x in _curve_names()


def _curve_params_ok(x: Any) -> bool:
    try:
        parse_curve_params(x)
    except ValueError:
        return False
    return True


def _goal_ok(x: Any) -> bool:
    return finite_list(3)(x) and not pose_problem(DEFAULT_BOUNDS, *x)


def parameter_table() -> list[Param]:
    curves = ", ".join(_curve_names())
    return [
        Param("reference_kind", ReferenceKind.TRAJECTORY.value, "What to publish: " + ", ".join(KIND_NAMES) + ".",
              "one of " + ", ".join(KIND_NAMES), one_of(*KIND_NAMES), read_only=False),
        Param("curve", "sinusoid", "Built-in curve of the trajectory or path.", "one of " + curves, _curve_ok,
              read_only=False),
        Param("curve_params", "", "Curve parameters: a YAML/JSON mapping in one string, '' for the defaults.",
              "a YAML/JSON mapping name -> value", _curve_params_ok, read_only=False),
        Param("start_time", 0.0, "Sim time at which the curve's time is 0 (trajectory), s.", "finite, >= 0 s",
              _start_time_ok, read_only=False),
        Param("duration", 10.0, "Length of the run the reference covers, s.", "finite, > 0 s", positive,
              read_only=False),
        Param("sample_period", 0.001, "Trajectory sample spacing, s (default: the control period).",
              "in [1e-6, 1] s", _sample_period_ok, read_only=False),
        Param("direction", "forward", "Direction of motion along the curve (sign of v in (21)).",
              "one of " + ", ".join(DIRECTIONS), one_of(*DIRECTIONS), read_only=False),
        Param("goal", [0.0, 0.0, 0.0], "Goal pose [x m, y m, theta rad] (goal).",
              f"3 finite numbers, |x|, |y| <= {DEFAULT_BOUNDS.workspace:g} m (the workspace)", _goal_ok,
              read_only=False),
        Param("wheelbase", 1.0, "Wheelbase l of the car, m.", "finite, > 0 m", positive, read_only=False),
    ]


def check_values(table: Sequence[Param], values: Mapping[str, Any]) -> None:
    """Raise ValueError naming the first invalid parameter (single values, then their combination)."""
    for p in table:
        problem = check_value(p, values[p.name])
        if problem:
            raise ValueError(problem)
    if values["reference_kind"] == ReferenceKind.TRAJECTORY:
        span = max(values["duration"] - values["start_time"], values["sample_period"])
        samples = int(math.ceil(span / values["sample_period"])) + 1
        if samples > MAX_TRAJECTORY_SAMPLES:
            raise ValueError(f"parameters 'duration' and 'sample_period' give {samples} trajectory samples; "
                             f"at most {MAX_TRAJECTORY_SAMPLES} (raise sample_period or shorten duration)")


def request_of(values: Mapping[str, Any]) -> ReferenceRequest:
    """The reference request of validated parameter ``values`` (``curve_params`` parsed)."""
    return ReferenceRequest(curve=values["curve"], params=parse_curve_params(values["curve_params"]),
                            start_time=values["start_time"], direction=values["direction"], goal=values["goal"],
                            wheelbase=values["wheelbase"], sample_period=values["sample_period"],
                            duration=values["duration"])


def build(values: Mapping[str, Any]) -> tuple[Any, list[tuple[str, Any]]]:
    """``(reference, messages)`` for validated parameter ``values``: the reference of the kind, and
    the ``(topic, message)`` pairs its row of the wire table packs, in publication order; ValueError
    when the curve refuses. For a trajectory: the ``reference_spec`` describing the whole, then the
    head of the table (its first :data:`~car_control.reference.spec.HEAD_SAMPLES` nodes, exact);
    both cost O(1) in the run's duration."""
    kind = ReferenceKind(values["reference_kind"])
    request = request_of(values)
    try:
        reference = build_from_request(kind, request)
    except ValueError as exc:
        raise ValueError(f"cannot build the {kind} reference from curve={values['curve']!r} "
                         f"curve_params={values['curve_params']!r}: {exc}") from None
    return reference, REFERENCE_WIRE[kind].encode(reference, request, int(round(values["start_time"] * 1e9)))


def _yaml_string_argument(text: str) -> str:
    """A string the ROS argument parser (YAML) reads back as this very string."""
    return json.dumps(text)


def planner_arguments(reference_kind: str = ReferenceKind.TRAJECTORY, curve: str = "",
                      curve_params: Mapping[str, Any] | None = None,
                      start_time: float = 0.0, duration: float = 10.0, sample_period: float = 0.001,
                      direction: str = "forward", goal: Sequence[float] = (0.0, 0.0, 0.0),
                      wheelbase: float = 1.0, use_sim_time: bool = True) -> list[str]:
    """The ``--ros-args`` list (``-p name:=value`` pairs) that starts the planner with these values."""
    args = ["-p", f"reference_kind:={reference_kind}"]
    if curve:
        args += ["-p", f"curve:={curve}"]
    args += ["-p", f"curve_params:={_yaml_string_argument(json.dumps(dict(curve_params or {})))}",
             "-p", f"start_time:={float(start_time)!r}", "-p", f"duration:={float(duration)!r}",
             "-p", f"sample_period:={float(sample_period)!r}", "-p", f"direction:={direction}",
             "-p", "goal:=[" + ", ".join(repr(float(v)) for v in goal) + "]",
             "-p", f"wheelbase:={float(wheelbase)!r}", "-p", f"use_sim_time:={'true' if use_sim_time else 'false'}"]
    return args


class PlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("planner")
        self.table = parameter_table()
        self.by_name = {p.name: p for p in self.table}
        descriptors = {}
        from car_common.ros.legacy_params import descriptor  # the shared descriptor format

        for p in self.table:
            descriptors[p.name] = descriptor(p)
            self.declare_parameter(p.name, p.default, descriptors[p.name])
        self.values = {p.name: coerce(p, self.get_parameter(p.name).value) for p in self.table}
        check_values(self.table, self.values)
        self.reference, self.messages = build(self.values)  # ValueError: refused at start-up

        # Every topic of every kind of the table (the kind can change at run time).
        self.publishers_by_topic = {}
        for wire in REFERENCE_WIRE.values():
            for topic, message_type in wire.publishes:
                if topic not in self.publishers_by_topic:
                    self.publishers_by_topic[topic] = self.create_publisher(message_type, topic, LATCHED)
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS, 10)
        self.publications = 0
        self.refusals = 0
        self.last_refusal = ""
        self._pending: tuple[dict, Any, list[tuple[str, Any]]] | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self.publish_diagnostics, clock=self._wall)
        self.publish_reference()

    # -- parameters -----------------------------------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        try:
            candidate = dict(self.values)
            touched = False
            for param in params:
                p = self.by_name.get(param.name)
                if p is None:
                    continue
                candidate[p.name] = coerce(p, param.value)
                touched = True
            if not touched:
                return SetParametersResult(successful=True)
            check_values(self.table, candidate)
            reference, messages = build(candidate)
        except ValueError as exc:
            self.refusals += 1
            self.last_refusal = str(exc)
            self.get_logger().error(f"refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        except Exception as exc:  # noqa: BLE001 - never crash in a callback
            self.refusals += 1
            self.last_refusal = f"{type(exc).__name__}: {exc}"
            return SetParametersResult(successful=False, reason=self.last_refusal)
        self._pending = (candidate, reference, messages)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params) -> None:
        if self._pending is None:
            return
        self.values, self.reference, self.messages = self._pending
        self._pending = None
        self.publish_reference()

    # -- publishing -------------------------------------------------------------------------------
    @property
    def kind(self) -> ReferenceKind:
        return ReferenceKind(self.values["reference_kind"])

    def publish_reference(self) -> None:
        """The kind's messages in order (a trajectory's spec first, so that a controller rarely
        sees the head alone)."""
        for topic, message in self.messages:
            self.publishers_by_topic[topic].publish(message)
        self.publications += 1
        self.get_logger().info(f"published {REFERENCE_WIRE[self.kind].topic}: {self._summary()}")
        self.publish_diagnostics()

    def _counts(self) -> dict[str, int]:
        """Sizes of the published reference (the wire table's ``counts`` of its own message)."""
        return REFERENCE_WIRE[self.kind].counts(self.reference, self.messages[-1][1])

    def _summary(self) -> str:
        v = self.values
        row = REFERENCE_KINDS[self.kind]
        if "curve" not in row.keys:
            return f"{self.kind} {list(v[row.required])}"
        size = ", ".join(f"{n} {name}" for name, n in list(self._counts().items())[:1])
        return (f"{v['curve']} {parse_curve_params(v['curve_params'])} {v['direction']}, {size}, "
                f"start {v['start_time']} s, duration {v['duration']} s")

    def publish_diagnostics(self) -> None:
        v = self.values
        topic = REFERENCE_WIRE[self.kind].topic
        status = DiagnosticStatus(name="planner", hardware_id="car_like_robot")
        status.level = DiagnosticStatus.OK
        status.message = f"publishing {topic}: {self._summary()}"
        kv = {name: (json.dumps(list(value)) if isinstance(value, (list, tuple)) else str(value))
              for name, value in v.items()}
        kv.update(topic=topic, publications=str(self.publications),
                  refusals=str(self.refusals), last_refusal=self.last_refusal)
        kv.update({name: str(n) for name, n in self._counts().items()})
        status.values = [KeyValue(key=k, value=val) for k, val in kv.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(msg)


def main(argv: list[str] | None = None) -> int:
    node, code = create_node("planner", PlannerNode, argv, lambda: __doc__)
    if node is None:
        return code
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    try:
        # The planner is idle once its latched references are out, but with use_sim_time every
        # /clock message (1 kHz in a run) would wake it and take CPU from the control loop.
        # Spinning at most every SPIN_PERIOD lets the (depth-1) clock queue absorb them, at the
        # price of up to SPIN_PERIOD latency on parameter changes.
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            time.sleep(SPIN_PERIOD)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
