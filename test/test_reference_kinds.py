"""The one table of reference kinds: every kind has a row in each part of it (pure, ROS, tools), the
planner publishes and the controller subscribes from it, and every kind goes through its ROS
message and back to the very reference the headless runner builds."""
from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from car_common import contract
from car_control.reference.kinds import KIND_NAMES, REFERENCE_KINDS, ReferenceKind, build_reference, reference_kind
from car_control.strategies import strategy_class, strategy_names
from car_tools.figures import KIND_FIGURES
from car_tools.metrics import KIND_METRICS
from car_tools.scenario_schema import SCHEMA

CONTRACT_TOPICS = {v for k, v in vars(contract).items() if k.isupper() and isinstance(v, str)}
#: One reference of each kind, built as the headless runner builds it.
ARGUMENTS = {
    ReferenceKind.TRAJECTORY: dict(curve="sinusoid", params={"amplitude": 0.5}, start_time=0.25, direction="backward"),
    ReferenceKind.PATH: dict(curve="cusp", params={}),
    ReferenceKind.GOAL: dict(goal=(1.0, -2.0, 3.0)),
}
COMMON = dict(wheelbase=1.0, sample_period=0.01, duration=4.0)


def test_the_enum_and_the_table_hold_the_same_kinds_in_the_same_order():
    assert list(REFERENCE_KINDS) == list(ReferenceKind)
    assert KIND_NAMES == ("trajectory", "path", "goal")
    assert set(ARGUMENTS) == set(ReferenceKind)   # this test covers every kind


@pytest.mark.parametrize("kind", list(ReferenceKind))
def test_every_kind_has_a_complete_pure_row(kind):
    row = REFERENCE_KINDS[kind]
    assert row.kind is kind and row.task
    assert row.topic in CONTRACT_TOPICS and not row.topic.startswith("/")
    assert row.required in row.keys
    for key in row.keys:                          # the scenario schema declares what the row uses
        assert f"reference.{key}" in SCHEMA, key
    assert callable(row.build)


def test_the_topics_of_the_kinds_are_distinct():
    topics = [row.topic for row in REFERENCE_KINDS.values()]
    assert len(set(topics)) == len(topics)


@pytest.mark.parametrize("kind", list(ReferenceKind))
def test_every_kind_has_a_row_in_the_tools(kind):
    assert callable(KIND_METRICS[kind].analyse) and callable(KIND_METRICS[kind].summary)
    assert callable(KIND_FIGURES[kind])


def test_the_scenario_offers_exactly_the_kinds():
    assert tuple(SCHEMA["reference.kind"].choices()) == KIND_NAMES


def test_kinds_are_the_enum_wherever_they_are_named():
    assert reference_kind("path") is ReferenceKind.PATH
    assert reference_kind(ReferenceKind.GOAL) is ReferenceKind.GOAL
    assert f"{ReferenceKind.TRAJECTORY}" == "trajectory" == ReferenceKind.TRAJECTORY
    with pytest.raises(ValueError, match="reference.kind must be one of trajectory, path, goal"):
        reference_kind("wander")


@pytest.mark.parametrize("name", strategy_names())
def test_every_strategy_takes_a_kind_of_the_table(name):
    cls = strategy_class(name)
    law = cls(1.0, trailers=(0.5,) if cls.uses_trailers else ())
    assert isinstance(law.reference_kind, ReferenceKind)
    assert law.reference_kind in REFERENCE_KINDS


@pytest.mark.parametrize("kind", list(ReferenceKind))
def test_the_tools_derive_metrics_and_a_summary_for_every_kind(kind, tmp_path):
    from car_tools.figures import write_figures
    from car_tools.metrics import analyse_run, summary_line

    reference = build_reference(kind, **ARGUMENTS[kind], **COMMON)
    t = np.linspace(0.0, 2.0, 201)
    arrays = {"t": t, "x": 0.1 * t, "y": 0.05 * t, "theta": 0.01 * t, "phi": 0.0 * t, "v1": 0.1 + 0 * t,
              "v2": 0.0 * t}
    metrics, plot = analyse_run(arrays, kind.value, reference, 1.0)
    assert metrics["kind"] == kind.value and metrics["rows"] == t.size
    assert plot["kind"] is kind
    assert summary_line(metrics) != "no metrics"
    files = write_figures(tmp_path, arrays, plot["kind"], 1.0, "demo", ref_states=plot.get("ref_states"),
                          err=plot.get("err"), goal=plot.get("goal"), path_xy=plot.get("path_xy"))
    assert len(files) == 3 and all(f.is_file() for f in files)


# --------------------------------------------------------------------------- the ROS part
needs_ros = pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="needs rclpy")


@needs_ros
@pytest.mark.parametrize("kind", list(ReferenceKind))
def test_every_kind_has_a_wire_row_on_its_topic(kind):
    from car_control.nodes.reference_wire import REFERENCE_WIRE

    wire = REFERENCE_WIRE[kind]
    assert wire.kind is kind and wire.topic == REFERENCE_KINDS[kind].topic
    assert wire.publishes[-1] == (wire.topic, wire.message_type)   # the kind's own message comes last
    assert all(topic in CONTRACT_TOPICS for topic, _ in wire.publishes)


def _wired(msg):
    """The message as a subscriber gets it: serialized, and (raw subscriptions aside) back."""
    from rclpy.serialization import deserialize_message, serialize_message

    return serialize_message(msg), deserialize_message(serialize_message(msg), type(msg))


@needs_ros
@pytest.mark.parametrize("kind", list(ReferenceKind))
def test_round_trip_of_every_kind(kind):
    """planner: build, encode -> the wire -> controller: decode, the same reference as built."""
    from car_control.nodes.reference_wire import REFERENCE_WIRE
    from car_control.reference.builder import ReferenceRequest
    from car_control.reference.spec import is_head_of, spec_to_trajectory

    request = ReferenceRequest(**ARGUMENTS[kind], **COMMON)
    built = build_reference(kind, **ARGUMENTS[kind], **COMMON)
    wire = REFERENCE_WIRE[kind]
    messages = wire.encode(built, request, 250_000_000)
    assert [topic for topic, _ in messages] == [topic for topic, _ in wire.publishes]
    raw, msg = _wired(messages[-1][1])
    received, reason = wire.decode(raw if wire.raw else msg)
    assert received is not None, reason
    if kind is ReferenceKind.TRAJECTORY:
        whole, reason = spec_to_trajectory(messages[0][1].data)
        assert whole is not None, reason
        assert is_head_of(received, whole)
        for t in np.linspace(0.0, COMMON["duration"], 97):
            assert whole.sample(t) == built.sample(t)          # the spec: bit for bit
        for t in np.linspace(0.0, received.end_time_ns * 1e-9, 31):
            a, b = received.sample(t), built.sample(t)         # the head: theta through the quaternion
            assert (a.x, a.y, a.dx, a.dy, a.direction) == (b.x, b.y, b.dx, b.dy, b.direction)
    elif kind is ReferenceKind.PATH:
        assert type(received) is type(built)
        for got, want in zip(getattr(received, "segments", [received]), getattr(built, "segments", [built])):
            assert (got.s, got.x, got.y, got.c) == (want.s, want.x, want.y, want.c)
    else:
        assert (received.x, received.y) == (built.x, built.y)
        assert math.isclose(received.theta, built.theta, abs_tol=1e-15)


@pytest.fixture(scope="module")
def nodes(ros_domain_id):
    """A planner and a controller in this process (no spinning: only their topics are read)."""
    import rclpy

    from car_control.nodes.controller_node import ControllerNode
    from car_control.nodes.planner_node import PlannerNode

    rclpy.init()
    made = []
    try:
        made = [PlannerNode(), ControllerNode()]
        yield made
    finally:
        for node in made:
            node.destroy_node()
        rclpy.try_shutdown()


def _names(endpoints) -> set[str]:
    return {e.topic_name.lstrip("/") for e in endpoints}


@needs_ros
def test_the_planner_publishes_and_the_controller_subscribes_the_topics_of_the_table(nodes):
    from car_control.nodes.reference_wire import REFERENCE_WIRE

    planner, controller = nodes
    table = {topic for wire in REFERENCE_WIRE.values() for topic, _ in wire.publishes}
    assert {row.topic for row in REFERENCE_KINDS.values()} | {contract.REFERENCE_SPEC} == table
    published = _names(planner.publishers) & CONTRACT_TOPICS - {contract.DIAGNOSTICS.lstrip("/")}
    subscribed = _names(controller.subscriptions) & table
    assert published == table
    assert subscribed == table
