"""Reference planner node (executable ``planner``): builds the reference of a run and publishes it latched.

A thin ROS shell around the table of reference kinds: it builds the reference with
:func:`car_control.reference.kinds.build_from_request` (the call the headless runner makes, through
``build_reference``), so ROS and headless runs follow identical references, and publishes what the
kind's row of :data:`car_control.nodes.reference_wire.REFERENCE_WIRE` packs.

Parameters (``--ros-args -p name:=value``; ``planner --help`` lists them with their defaults and
valid ranges, generated from :func:`parameter_table`): ``reference_kind``, ``curve``,
``curve_params``, ``start_time``, ``duration``, ``sample_period``, ``direction``, ``goal`` and
``wheelbase``. Every one may be changed at run time; a change that is accepted rebuilds and
republishes the reference. ``curve_params`` is ONE string holding a YAML/JSON mapping; on a command
line quote it so the ROS argument parser keeps it a string: ``-p 'curve_params:="{amplitude: 1.0}"'``
(:func:`planner_arguments` does this). A trajectory has at most :data:`MAX_TRAJECTORY_SAMPLES`
samples.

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
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from car_common import contract
from car_common.bounds import DEFAULT_BOUNDS, pose_problem
from car_common.parameters import Spec, help_lines
from car_common.ros.params import ParameterUpdates, declare
from car_common.ros.qos import LATCHED
from car_common.ros.startup import create_node
from car_control.nodes.reference_wire import REFERENCE_WIRE
from car_control.reference.builder import DIRECTIONS, ReferenceRequest
from car_control.reference.kinds import KIND_NAMES, REFERENCE_KINDS, ReferenceKind, build_from_request

MAX_TRAJECTORY_SAMPLES = 1_000_000

SPIN_PERIOD = 0.02  # s between executor wake-ups (see main)


def _curve_names() -> list[str]:
    from car_control.curves import curve_names

    return curve_names()


CURVE_PARAMS_TEXT = "a YAML/JSON mapping name -> value"


def _load_curve_params(text: Any) -> tuple[dict[str, Any], str]:
    """``(params, "")`` from the ``curve_params`` string (YAML or JSON mapping; '' = {}), or
    ``({}, what is wrong)``."""
    if not isinstance(text, str):
        return {}, "not a string"
    if not text.strip():
        return {}, ""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        return {}, f"{getattr(exc, 'problem', None) or type(exc).__name__}{where}"
    if value is None:
        return {}, ""
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        return {}, "not a mapping with string keys"
    return value, ""


def curve_params_problem(text: Any) -> str:
    """``""`` when ``text`` is a valid ``curve_params`` string, else what is wrong with it."""
    return _load_curve_params(text)[1]


def parse_curve_params(text: Any) -> dict[str, Any]:
    """The curve parameters from the ``curve_params`` string (YAML or JSON mapping; '' = {});
    ValueError naming the parameter and what it must be."""
    value, problem = _load_curve_params(text)
    if problem:
        raise ValueError(f"parameter 'curve_params' must be {CURVE_PARAMS_TEXT}, got {text!r} ({problem})")
    return value


def parameter_table() -> list[Spec]:
    """The planner's parameters (every one may be changed at run time)."""
    return [
        Spec("reference_kind", ReferenceKind.TRAJECTORY.value, "What to publish.", choices=tuple(KIND_NAMES),
             read_only=False),
        Spec("curve", "sinusoid", "Built-in curve of the trajectory or path.", choices=tuple(_curve_names()),
             read_only=False),
        Spec("curve_params", "", "Curve parameters: a YAML/JSON mapping in one string, '' for the curve's "
             "defaults.", check=curve_params_problem, check_text=CURVE_PARAMS_TEXT,
             read_only=False),
        Spec("start_time", 0.0, "Sim time at which the curve's time is 0 (trajectory).", "s", minimum=0.0,
             read_only=False),
        Spec("duration", 10.0, "Length of the run: a trajectory covers sim time [start_time, duration] (at "
             "least one period), a path the curve over [0, duration].", "s", minimum=0.0, exclusive_minimum=True,
             read_only=False),
        Spec("sample_period", 0.001, "Trajectory sample spacing (default: the control period).", "s",
             minimum=1e-6, maximum=1.0, read_only=False),
        Spec("direction", "forward", "Direction of motion along the curve (sign of v in (21)).",
             choices=tuple(DIRECTIONS), read_only=False),
        Spec("goal", [0.0, 0.0, 0.0], "Goal pose [x m, y m, theta rad] (goal).", length=3,
             check=lambda g: pose_problem(DEFAULT_BOUNDS, *g),
             check_text=f"|x|, |y| <= {DEFAULT_BOUNDS.workspace:g} m (the workspace)", read_only=False),
        Spec("wheelbase", 1.0, "Wheelbase l of the car.", "m", minimum=0.0, exclusive_minimum=True,
             read_only=False),
    ]


def check_samples(values: Mapping[str, Any]) -> None:
    """Raise ValueError when a trajectory of validated ``values`` would exceed
    :data:`MAX_TRAJECTORY_SAMPLES` (the one rule across parameters)."""
    if values["reference_kind"] == ReferenceKind.TRAJECTORY:
        span = max(values["duration"] - values["start_time"], values["sample_period"])
        samples = int(math.ceil(span / values["sample_period"])) + 1
        if samples > MAX_TRAJECTORY_SAMPLES:
            raise ValueError(f"parameters 'duration' and 'sample_period' give {samples} trajectory samples; "
                             f"at most {MAX_TRAJECTORY_SAMPLES} (raise sample_period or shorten duration)")


def help_text() -> str:
    return "\n".join([__doc__, "Parameters (--ros-args -p name:=value):", *help_lines(parameter_table())])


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
        table = parameter_table()
        self.values = declare(self, table)   # ValueError: refused at start-up
        check_samples(self.values)
        self.reference, self.messages = build(self.values)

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
        self.updates = ParameterUpdates(self, table, self.values, self._check, self._apply, self._refused)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self.publish_diagnostics, clock=self._wall)
        self.publish_reference()

    # -- parameters -----------------------------------------------------------------------------
    def _check(self, values: dict[str, Any], changed: set[str]) -> tuple[Any, list[tuple[str, Any]]]:
        """The reference and messages of a candidate set of values (no side effect)."""
        check_samples(values)
        return build(values)

    def _apply(self, values: dict[str, Any], changed: set[str], built: tuple[Any, list[tuple[str, Any]]]) -> None:
        self.values = values
        self.reference, self.messages = built
        self.publish_reference()

    def _refused(self, reason: str) -> None:
        self.refusals += 1
        self.last_refusal = reason
        self.get_logger().error(f"refused: {reason}")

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
    node, code = create_node("planner", PlannerNode, argv, help_text)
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
