"""The ``reference_spec`` of a trajectory (pure JSON text): the planner's whole trajectory in O(1).

``{"format": "car_like_robot/reference_spec/1", "kind": "trajectory", "curve", "params",
"start_time", "direction", "duration", "sample_period", "wheelbase", "samples", "start_time_ns",
"end_time_ns", "head_samples", "head_end_ns"}``: the arguments of
:func:`car_control.reference.kinds.build_reference` (floats written exactly), the table's node
count and end, and the size and last node time of the head published on ``reference_trajectory``.

- The receiver builds the trajectory with that very call (:func:`spec_to_trajectory`), so it
  samples exactly what the planner and the headless runner sample; the message and the object
  are O(1) in the run's duration. A ``reference_trajectory`` matching the spec's head
  (:func:`is_head_of`) is then redundant; any other trajectory stands on its own.
- The planner publishes the spec before the head. Should a controller get the head first, it
  answers from the head until the spec arrives: the same nodes, so the same samples up to the
  head's last node (theta through the quaternion, to ~1e-16).

It travels as a std_msgs/String on :data:`car_common.contract.REFERENCE_SPEC` (latched); the
message itself is packed in :mod:`car_control.nodes.reference_wire`.
"""
from __future__ import annotations

import json
from typing import Any

from car_control.reference.kinds import ReferenceKind, build_reference

#: ``format`` of a reference spec.
SPEC_FORMAT = "car_like_robot/reference_spec/1"
#: Nodes of the table the planner puts on ``reference_trajectory`` (its head; bounded whatever the run).
HEAD_SAMPLES = 2000
_SPEC_KEYS = ("curve", "params", "start_time", "direction", "duration", "sample_period", "wheelbase")


def trajectory_spec(curve: str, params: Any, start_time: float, direction: str, duration: float,
                    sample_period: float, wheelbase: float, reference: Any, head: Any) -> str:
    """The ``reference_spec`` text (JSON) of a trajectory reference built by
    ``build_reference(ReferenceKind.TRAJECTORY, curve, params, start_time, direction,
    wheelbase=, sample_period=, duration=)`` (``reference``, a ``CurveTrajectory``), whose first
    nodes ``head`` go on ``reference_trajectory``. Floats are written with ``repr`` (exact)."""
    return json.dumps({
        "format": SPEC_FORMAT, "kind": ReferenceKind.TRAJECTORY.value, "curve": str(curve),
        "params": dict(params or {}),
        "start_time": float(start_time), "direction": str(direction), "duration": float(duration),
        "sample_period": float(sample_period), "wheelbase": float(wheelbase),
        "samples": len(reference), "start_time_ns": int(reference.start_time_ns),
        "end_time_ns": int(reference.end_time_ns),
        "head_samples": len(head), "head_end_ns": int(head.end_time_ns)}, sort_keys=True)


def spec_to_trajectory(text: str) -> tuple[Any | None, str]:
    """The ``CurveTrajectory`` a ``reference_spec`` describes, built by the very call the planner
    and the headless runner make (so its samples are theirs, bit for bit), or ``(None, reason)``.
    The result carries the spec as ``.spec``. Never raises."""
    try:
        spec = json.loads(text)
        if not isinstance(spec, dict) or spec.get("format") != SPEC_FORMAT:
            return None, f"not a {SPEC_FORMAT} JSON object"
        if spec.get("kind") != ReferenceKind.TRAJECTORY.value:
            return None, f"spec kind must be trajectory, got {spec.get('kind')!r}"
        missing = [k for k in _SPEC_KEYS + ("samples",) if k not in spec]
        if missing:
            return None, f"spec lacks {', '.join(missing)}"
        if not isinstance(spec["params"], dict):
            return None, "spec params must be a mapping"
        reference = build_reference(
            ReferenceKind.TRAJECTORY, spec["curve"], spec["params"], float(spec["start_time"]), spec["direction"],
            wheelbase=float(spec["wheelbase"]), sample_period=float(spec["sample_period"]),
            duration=float(spec["duration"]))
        if len(reference) != spec["samples"]:
            return None, f"spec says {spec['samples']} samples, it builds {len(reference)}"
        reference.spec = spec
        return reference, ""
    except Exception as exc:  # noqa: BLE001 - a parser never raises
        return None, f"malformed reference spec: {type(exc).__name__}: {exc}"


def is_head_of(trajectory: Any, reference: Any) -> bool:
    """True when ``trajectory`` (a received table) is the head the planner published beside the
    spec of ``reference``: same start, node count and last node time, and the same positions at its
    first and last nodes (carried exactly), so a re-parameterised curve with the same timing is not
    taken for the old one's head."""
    spec = getattr(reference, "spec", None)
    if not spec or not (int(trajectory.start_time_ns) == spec.get("start_time_ns")
                        and len(trajectory) == spec.get("head_samples")
                        and int(trajectory.end_time_ns) == spec.get("head_end_ns")):
        return False
    try:
        for i in (0, len(trajectory) - 1):
            _, row, _, _ = reference._node(i)
            if (float(trajectory.x[i]), float(trajectory.y[i])) != (row[0], row[1]):
                return False
    except Exception:  # noqa: BLE001 - whatever it is, it is not this spec's head
        return False
    return True

