"""The one interface every control strategy implements, and its gain declarations (pure).

A strategy is a small object: which reference it needs (``reference_kind``), ``reset()``, and
``command(t, state, reference)`` returning the chapter's inputs v1 (m/s) and v2 (rad/s) plus
diagnostics. Gains are declared as a dataclass whose field defaults are the chapter's values;
:func:`gain` and :func:`choice` attach the documentation and the valid range used to validate them
(and, in the controller node, to declare ROS parameters ``<strategy>.<gain>``).

Callers should use :meth:`Strategy.safe_command` (the controller node and the headless runner both
do, so they stay bit-equal). It is the input guard of every law (design.md, "Time and stepping"),
with the physical bounds of :mod:`car_common.bounds`:

- a state beyond the bounds (non-finite, outside the workspace, |phi| too large) is refused: the
  law is not called, the output is a stop (v1 = 0, v2 = 0) with ``refused`` naming the reason, and
  the strategy is reset, so the next state is answered exactly as a fresh strategy would;
- a non-finite command becomes a stop, reported as guard ``non_finite_command``;
- a command beyond the speed or steering-rate bound is clipped to it (saturated), reported in
  ``saturated`` and as guard ``saturated_<bound>``.
"""
from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping, Sequence

from car_common.bounds import DEFAULT_BOUNDS, Bounds, saturate_command, state_problem
from car_control.reference.kinds import ReferenceKind
from car_control.reference.types import Reference

State = tuple[float, float, float, float]  # x (m), y (m), theta (rad), phi (rad)


def gain(default: float | Sequence[float], doc: str, *, minimum: float = -math.inf,
         maximum: float = math.inf, exclusive_minimum: bool = False, nonzero: bool = False,
         length: int | None = None, integer: bool = False) -> Any:
    """Declare a numeric gain (a scalar, or a list when ``default`` is a list) with its valid range."""
    meta = {"doc": doc, "minimum": minimum, "maximum": maximum, "exclusive_minimum": exclusive_minimum,
            "nonzero": nonzero, "length": length, "integer": integer, "kind": "number"}
    if isinstance(default, (list, tuple)):
        value = tuple(float(v) for v in default)
        return field(default=value, metadata=meta)
    return field(default=default, metadata=meta)


def choice(default: str, choices: Sequence[str], doc: str) -> Any:
    """Declare an option that takes one of ``choices``."""
    return field(default=default, metadata={"doc": doc, "choices": tuple(choices), "kind": "choice"})


def describe_range(meta: Mapping[str, Any]) -> str:
    """Human-readable valid range of a gain, for error messages and parameter descriptors."""
    if meta["kind"] == "choice":
        return "one of " + ", ".join(meta["choices"])
    lo, hi = meta["minimum"], meta["maximum"]
    parts = []
    if lo > -math.inf:
        parts.append(("> " if meta["exclusive_minimum"] else ">= ") + f"{lo:g}")
    if hi < math.inf:
        parts.append(f"<= {hi:g}")
    if meta["nonzero"]:
        parts.append("nonzero")
    if meta["integer"]:
        parts.append("an integer")
    text = "finite" + ("" if not parts else ", " + ", ".join(parts))
    if meta.get("length"):
        text = f"a list of {meta['length']} numbers, each " + text
    return text


def _check_number(name: str, value: Any, meta: Mapping[str, Any]) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number ({describe_range(meta)}), got {value!r}") from None
    ok = math.isfinite(number)
    ok = ok and (number > meta["minimum"] if meta["exclusive_minimum"] else number >= meta["minimum"])
    ok = ok and number <= meta["maximum"] and not (meta["nonzero"] and number == 0.0)
    ok = ok and not (meta["integer"] and number != int(number))
    if not ok:
        raise ValueError(f"{name} must be {describe_range(meta)}, got {value!r}")
    return number


def validate_gains(prefix: str, gains_type: type, values: Mapping[str, Any] | None) -> Any:
    """Build ``gains_type`` from defaults overridden by ``values``, refusing bad names or values.

    Errors name the parameter as ``<prefix>.<gain>`` and state its valid range.
    """
    values = dict(values or {})
    fields = {f.name: f for f in dataclasses.fields(gains_type)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ValueError(f"unknown gain(s) {', '.join(f'{prefix}.{u}' for u in unknown)}; "
                         f"known: {', '.join(sorted(fields)) or '(none)'}")
    out: dict[str, Any] = {}
    for name, f in fields.items():
        value = values.get(name, f.default)
        meta = f.metadata
        full = f"{prefix}.{name}"
        if meta.get("kind") == "choice":
            if value not in meta["choices"]:
                raise ValueError(f"{full} must be {describe_range(meta)}, got {value!r}")
            out[name] = value
        elif isinstance(f.default, tuple):
            if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
                raise ValueError(f"{full} must be {describe_range(meta)}, got {value!r}")
            if meta.get("length") and len(value) != meta["length"]:
                raise ValueError(f"{full} must be {describe_range(meta)}, got {len(value)} values")
            out[name] = tuple(_check_number(full, v, meta) for v in value)
        else:
            number = _check_number(full, value, meta)
            out[name] = int(number) if meta["integer"] else number
    return gains_type(**out)


@dataclass(frozen=True)
class NoGains:
    """For strategies without gains."""


@dataclass
class StrategyOutput:
    """A command in the chapter's inputs and what the law wants to say about it."""

    drive_velocity: float  # v1, m/s
    steering_rate: float   # v2, rad/s
    diagnostics: dict[str, float | str] = field(default_factory=dict)
    guard: str = ""        # non-empty when a guard changed the command (space-separated names)
    refused: str = ""      # reason key (car_common.bounds) when the state was refused; the output is a stop
    saturated: str = ""    # the bounds that clipped the command (space-separated reason keys)


class Strategy(ABC):
    """Base class of every control law. Subclasses set ``name``, ``reference_kind`` (or override
    the property), ``Gains``, and implement :meth:`command`; laws with internal state (dynamic
    compensators, sampled gains) implement :meth:`reset`."""

    name: ClassVar[str] = ""
    Gains: ClassVar[type] = NoGains
    _reference_kind: ClassVar[ReferenceKind] = ReferenceKind.TRAJECTORY

    def __init__(self, wheelbase: float, gains: Mapping[str, Any] | None = None):
        if not (math.isfinite(wheelbase) and wheelbase > 0):
            raise ValueError(f"wheelbase must be > 0 m, got {wheelbase!r}")
        self.wheelbase = float(wheelbase)
        self.gains = validate_gains(self.name, self.Gains, gains)
        self.reset()

    @property
    def reference_kind(self) -> ReferenceKind:
        """The reference this strategy needs: trajectory, path or goal."""
        return self._reference_kind

    def reset(self) -> None:
        """Forget any internal state; the next command starts the law afresh."""

    @abstractmethod
    def command(self, t: float, state: State, reference: Reference) -> StrategyOutput:
        """The command at sim time ``t`` (s) for measured ``state`` and ``reference`` (of the
        strategy's :attr:`reference_kind`: a trajectory, a path or a goal)."""

    def safe_command(self, t: float, state: State, reference: Reference,
                     bounds: Bounds = DEFAULT_BOUNDS) -> StrategyOutput:
        """:meth:`command` behind the input guard: always finite and within ``bounds``.

        A state beyond ``bounds`` is refused (no call of the law, a stop, ``refused`` set, the
        strategy reset); a non-finite command becomes a stop; a command beyond the speed or
        steering-rate bound is saturated (clipped), reported in ``saturated`` and ``guard``.
        """
        problem = state_problem(bounds, *state)
        if problem:
            self.reset()
            return StrategyOutput(0.0, 0.0, {}, refused=problem)
        out = self.command(t, state, reference)
        v1, v2 = out.drive_velocity, out.steering_rate
        if not (math.isfinite(v1) and math.isfinite(v2)):
            diagnostics = {k: v for k, v in out.diagnostics.items()
                           if isinstance(v, str) or math.isfinite(v)}
            return StrategyOutput(0.0, 0.0, diagnostics, guard=(out.guard + " " if out.guard else "") + "non_finite_command")
        if abs(v1) > bounds.max_speed or abs(v2) > bounds.max_steering_rate:
            v1, v2, what = saturate_command(bounds, v1, v2)
            tokens = " ".join(f"saturated_{w}" for w in what.split())
            return StrategyOutput(v1, v2, out.diagnostics, guard=(out.guard + " " if out.guard else "") + tokens,
                                  saturated=what)
        return out
