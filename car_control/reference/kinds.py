"""The kinds of reference and the one table of what each is (pure).

:class:`ReferenceKind` names the chapter's three motion tasks (Fig. 1); :data:`REFERENCE_KINDS`
holds, for each, what every layer derives from it:

- ``topic``: where the planner publishes it and the controller listens (:mod:`car_common.contract`);
- ``keys``: the scenario's ``reference.*`` keys it is built from, and ``required`` among them;
- ``build``: its builder (:mod:`car_control.reference.builder`), which :func:`build_reference` calls.

The other parts of the table are keyed by the same enum, each in the layer that owns it: the ROS
message types and codecs in :data:`car_control.nodes.reference_wire.REFERENCE_WIRE`, the metrics
and figures in :data:`car_tools.metrics.KIND_METRICS` and :data:`car_tools.figures.KIND_FIGURES`.
``test/test_reference_kinds.py`` checks that every kind has a row in each.

Adding a kind: a member and its row here (a builder beside the others in
:mod:`car_control.reference.builder`), its topic name in :mod:`car_common.contract`, its codec row
in :mod:`car_control.nodes.reference_wire`, its metrics row in :mod:`car_tools.metrics` and its
figure row in :mod:`car_tools.figures`; the controller node still has one receive callback per kind
(``on_reference`` beside its subscriptions). The test names any part left out.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

from car_common import contract
from car_control.reference.builder import (
    ReferenceRequest,
    build_goal,
    build_path_reference,
    build_trajectory,
    check_request,
)


class ReferenceKind(enum.StrEnum):
    """What a strategy follows; the value is the scenario's ``reference.kind`` and the planner's
    ``reference_kind`` (a str: ``ReferenceKind.PATH == "path"``, and it prints as ``path``)."""

    TRAJECTORY = "trajectory"
    PATH = "path"
    GOAL = "goal"


#: The scenario keys a curve-made reference is built from.
CURVE_KEYS = ("curve", "params", "start_time", "direction")


@dataclass(frozen=True)
class KindRow:
    """One kind of reference: its topic, the scenario keys it is built from, its builder."""

    kind: ReferenceKind
    topic: str                    #: relative topic name (car_common.contract)
    task: str                     #: the motion task, in the chapter's words
    keys: tuple[str, ...]         #: ``reference.*`` keys it uses (the others are refused)
    required: str                 #: the key among them it cannot do without
    build: Callable[[ReferenceRequest], Any]


#: The table of reference kinds.
REFERENCE_KINDS: Mapping[ReferenceKind, KindRow] = MappingProxyType({
    ReferenceKind.TRAJECTORY: KindRow(ReferenceKind.TRAJECTORY, contract.REFERENCE_TRAJECTORY,
                                      "trajectory tracking (Sect. 3)", CURVE_KEYS, "curve", build_trajectory),
    ReferenceKind.PATH: KindRow(ReferenceKind.PATH, contract.REFERENCE_PATH,
                                "path following (Sect. 2.3, 3.3)", CURVE_KEYS, "curve", build_path_reference),
    ReferenceKind.GOAL: KindRow(ReferenceKind.GOAL, contract.GOAL_POSE,
                                "point stabilisation (Sect. 4)", ("goal",), "goal", build_goal),
})

#: The kinds' names, in table order.
KIND_NAMES = tuple(k.value for k in ReferenceKind)


def reference_kind(kind: Any) -> ReferenceKind:
    """``kind`` (a :class:`ReferenceKind` or its name) as the enum; ValueError naming the kinds."""
    try:
        return ReferenceKind(getattr(kind, "value", kind))
    except ValueError:
        raise ValueError(f"reference.kind must be one of {', '.join(KIND_NAMES)}, got {kind!r}") from None


def build_reference(kind: Any, curve: str = "", params: Mapping[str, Any] | None = None,
                    start_time: float = 0.0, direction: str = "forward",
                    goal: Sequence[float] = (0.0, 0.0, 0.0), *, wheelbase: float,
                    sample_period: float, duration: float) -> Any:
    """The reference a strategy consumes, for a run over sim time ``[0, duration]`` (s): the
    builder of ``kind``'s row called with a :class:`~car_control.reference.builder.ReferenceRequest`
    of the other arguments (see there)."""
    request = ReferenceRequest(curve=curve, params=dict(params or {}), start_time=start_time, direction=direction,
                               goal=goal, wheelbase=wheelbase, sample_period=sample_period, duration=duration)
    return build_from_request(kind, request)


def build_from_request(kind: Any, request: ReferenceRequest) -> Any:
    """The reference of ``kind`` built from ``request``: the shared checks, the kind's required key
    given, then the kind's builder."""
    row = REFERENCE_KINDS[reference_kind(kind)]
    check_request(request)
    if not getattr(request, row.required):
        raise ValueError(f"reference.{row.required} is required for a {row.kind} reference")
    return row.build(request)


def build_reference_from_spec(spec: Any, wheelbase: float, sample_period: float, duration: float) -> Any:
    """:func:`build_reference` from an object with attributes kind, curve, params, start_time,
    direction and goal (such as ``car_tools.scenario.ReferenceSpec``)."""
    return build_reference(spec.kind, getattr(spec, "curve", ""), getattr(spec, "params", None),
                           getattr(spec, "start_time", 0.0), getattr(spec, "direction", "forward"),
                           getattr(spec, "goal", (0.0, 0.0, 0.0)), wheelbase=wheelbase,
                           sample_period=sample_period, duration=duration)
