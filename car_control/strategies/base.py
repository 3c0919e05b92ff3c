"""The one interface every control strategy implements, and its gain declarations (pure).

A strategy is a small object: which reference it needs (``reference_kind``), ``reset()``, and
``command(t, state, reference)`` returning the chapter's inputs v1 (m/s) and v2 (rad/s) plus
diagnostics. Gains are declared as a dataclass whose field defaults are the chapter's values;
:func:`gain` and :func:`choice` attach a :class:`car_common.parameters.Spec` (documentation and
valid range) from which they are validated and, in the controller node, declared as ROS parameters
``<strategy>.<gain>`` (and written to ``config/strategies/`` by ``car params --write``).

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
from car_common.parameters import FLOAT, FLOAT_LIST, INT, STR, Spec, renamed, validate
from car_control.reference.kinds import ReferenceKind
from car_control.reference.types import Reference

State = tuple[float, float, float, float]  # x (m), y (m), theta (rad), phi (rad)
#: With N trailers: (x, y, theta, phi, theta_1, ..., theta_N), theta_i the absolute heading of trailer
#: i (rad); see :mod:`car_common.trailer_geometry`.
TrailerState = tuple[float, ...]


def gain(default: float | Sequence[float], doc: str, *, minimum: float = -math.inf,
         maximum: float = math.inf, exclusive_minimum: bool = False, exclusive_maximum: bool = False,
         nonzero: bool = False, length: int | None = None, integer: bool = False, unit: str = "") -> Any:
    """Declare a numeric gain (a scalar, or a list when ``default`` is a list) with its valid range:
    a dataclass field whose metadata holds the gain's :class:`car_common.parameters.Spec`."""
    if isinstance(default, (list, tuple)):
        value: Any = tuple(float(v) for v in default)
        kind, declared = FLOAT_LIST, [float(v) for v in default]
    else:
        value, kind = default, (INT if integer else FLOAT)
        declared = int(default) if integer else float(default)
    spec = Spec("", declared, doc, unit=unit, type=kind, minimum=minimum,
                maximum=maximum, exclusive_minimum=exclusive_minimum, exclusive_maximum=exclusive_maximum,
                nonzero=nonzero, length=length,
                read_only=False)
    return field(default=value, metadata={"spec": spec, "doc": doc})


def choice(default: str, choices: Sequence[str], doc: str) -> Any:
    """Declare an option that takes one of ``choices``."""
    spec = Spec("", default, doc, type=STR, choices=tuple(choices), read_only=False)
    return field(default=default, metadata={"spec": spec, "doc": doc})


def gain_spec(f: dataclasses.Field, prefix: str = "") -> Spec:
    """The :class:`~car_common.parameters.Spec` of gain field ``f``, named ``<prefix>.<gain>``
    (a field declared without :func:`gain` gets one from its default, with no range)."""
    name = f"{prefix}.{f.name}" if prefix else f.name
    spec = f.metadata.get("spec")
    if spec is None:
        default = list(f.default) if isinstance(f.default, tuple) else f.default
        return Spec(name, default, "", read_only=False)
    return renamed(spec, name)


def gain_specs(gains_type: type, prefix: str = "") -> list[Spec]:
    """The specs of every gain of a ``Gains`` dataclass, named ``<prefix>.<gain>``."""
    return [gain_spec(f, prefix) for f in dataclasses.fields(gains_type)]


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
        spec = gain_spec(f, prefix)
        value = validate(spec, values.get(name, f.default), label=spec.name)
        out[name] = tuple(value) if isinstance(value, list) else value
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
    #: The point of the car the law steers onto its reference: "rear_axle" (the midpoint of the rear
    #: axle, the state's (x, y)) or "front_axle" (x + l cos(theta), y + l sin(theta)). Metrics and
    #: ``car compare`` measure the tracking error at this point.
    steered_point: ClassVar[str] = "rear_axle"
    #: True for laws of a car towing trailers: they are given the state with the trailer headings,
    #: ``(x, y, theta, phi, theta_1..theta_N)``, and need ``trailers`` (N >= 1). The car's own laws
    #: get ``(x, y, theta, phi)`` also when the car tows trailers (which then just follow).
    uses_trailers: ClassVar[bool] = False
    #: The reference curves (``reference.curve``) the law can follow; empty: any. Scenario files
    #: naming another curve are refused when they are checked.
    accepted_curves: ClassVar[tuple[str, ...]] = ()

    def __init__(self, wheelbase: float, gains: Mapping[str, Any] | None = None,
                 trailers: Sequence[float] = ()):
        if not (math.isfinite(wheelbase) and wheelbase > 0):
            raise ValueError(f"wheelbase must be > 0 m, got {wheelbase!r}")
        self.wheelbase = float(wheelbase)
        lengths = tuple(float(d) for d in trailers)
        if not all(math.isfinite(d) and d > 0 for d in lengths):
            raise ValueError(f"trailers must be lengths > 0 m, got {list(trailers)!r}")
        if self.uses_trailers and not lengths:
            raise ValueError(f"strategy {self.name!r} controls a car towing trailers: give trailers (>= 1 length, m)")
        #: d_1..d_N (m), hitch to axle; empty for the car alone
        self.trailer_lengths = lengths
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

    def safe_command(self, t: float, state: State | TrailerState, reference: Reference,
                     bounds: Bounds = DEFAULT_BOUNDS) -> StrategyOutput:
        """:meth:`command` behind the input guard: always finite and within ``bounds``.

        ``state`` may carry the trailer headings after the car's four values; only a law with
        :attr:`uses_trailers` is given them (the bounds apply to the car's four values; a non-finite
        trailer heading is refused as ``non_finite``).

        A state beyond ``bounds`` is refused (no call of the law, a stop, ``refused`` set, the
        strategy reset); a non-finite command becomes a stop; a command beyond the speed or
        steering-rate bound is saturated (clipped), reported in ``saturated`` and ``guard``.
        """
        problem = state_problem(bounds, *state[:4])
        if not problem and not all(math.isfinite(v) for v in state[4:]):
            problem = "non_finite"
        if problem:
            self.reset()
            return StrategyOutput(0.0, 0.0, {}, refused=problem)
        if self.uses_trailers:
            if len(state) != 4 + len(self.trailer_lengths):
                raise ValueError(f"state of length {len(state)} for {len(self.trailer_lengths)} trailers")
            out = self.command(t, tuple(state), reference)
        else:
            out = self.command(t, tuple(state[:4]) if len(state) != 4 else state, reference)
        v1, v2 = out.drive_velocity, out.steering_rate
        if not (math.isfinite(v1) and math.isfinite(v2)):
            diagnostics = {k: v for k, v in out.diagnostics.items()
                           if isinstance(v, str) or math.isfinite(v)}
            guard = (out.guard + " " if out.guard else "") + "non_finite_command"
            return StrategyOutput(0.0, 0.0, diagnostics, guard=guard)
        if abs(v1) > bounds.max_speed or abs(v2) > bounds.max_steering_rate:
            v1, v2, what = saturate_command(bounds, v1, v2)
            tokens = " ".join(f"saturated_{w}" for w in what.split())
            return StrategyOutput(v1, v2, out.diagnostics, guard=(out.guard + " " if out.guard else "") + tokens,
                                  saturated=what)
        return out
