"""Declaring validated ROS parameters from a small table (shared by the project's nodes).

Each entry names the parameter, its default, a description with units, and a check returning
the valid range as text when the value is refused. At start-up an invalid value raises
``ValueError`` naming the parameter and its valid range; nodes log it and exit non-zero.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    description: str
    valid: str = ""                               # the valid range, as text
    check: Callable[[Any], bool] | None = None    # True when the value is acceptable
    read_only: bool = True                        # changes at run time refused


def positive(x: Any) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


def non_negative(x: Any) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x) and x >= 0


def one_of(*choices: str) -> Callable[[Any], bool]:
    return lambda x: x in choices


def finite_list(n: int) -> Callable[[Any], bool]:
    return lambda x: len(x) == n and all(isinstance(v, (int, float)) and math.isfinite(v) for v in x)


def descriptor(p: Param) -> ParameterDescriptor:
    # The valid range is stated in the description and checked by check_value (rclpy's own range
    # check would refuse with a less helpful message and no way to accept an int for a float).
    text = p.description + (f" Valid: {p.valid}." if p.valid else "")
    return ParameterDescriptor(description=text, read_only=False, dynamic_typing=True)


def coerce(p: Param, value: Any) -> Any:
    """Accept an integer where a float is expected (``-p wheelbase:=1``) and lists of ints."""
    if isinstance(p.default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(p.default, list) and isinstance(value, (list, tuple)) and p.default and \
            isinstance(p.default[0], float):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return value


def check_value(p: Param, value: Any) -> str:
    """'' when ``value`` is valid for ``p``, else the refusal message."""
    if p.check is not None and not p.check(value):
        return f"parameter '{p.name}' must be {p.valid}, got {value!r}"
    return ""


def declare(node, table: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter of ``table`` on ``node``; returns the values, validated."""
    values: dict[str, Any] = {}
    for p in table:
        node.declare_parameter(p.name, p.default, descriptor(p))
        value = node.get_parameter(p.name).value
        value = coerce(p, value)
        problem = check_value(p, value)
        if problem:
            raise ValueError(problem)
        values[p.name] = value
    return values


def refuse_read_only(table: Sequence[Param]) -> Callable:
    """An on-set-parameters callback refusing invalid values and changes to read-only ones."""
    by_name = {p.name: p for p in table}

    def callback(params) -> SetParametersResult:
        for param in params:
            p = by_name.get(param.name)
            if p is None:
                continue
            if p.read_only:
                return SetParametersResult(successful=False,
                                           reason=f"parameter '{p.name}' can only be set at start-up")
            problem = check_value(p, coerce(p, param.value))
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    return callback


_BOUND_DOCS = {
    "max_speed": "Input guard: largest |v1| (drive velocity) of a command, m/s.",
    "max_steering_rate": "Input guard: largest |v2| (steering rate) of a command, rad/s.",
    "max_steering_angle": "Input guard: largest |phi| (steering angle) of a state or set-point, rad.",
    "workspace": "Input guard: largest |x|, |y| of a state, pose or reference point, m.",
}


def bound_params(read_only: bool = True) -> list[Param]:
    """The input guard's physical bounds (:class:`car_common.bounds.Bounds`) as node parameters of
    the same names, defaults and valid ranges."""
    import dataclasses

    from car_common.bounds import BOUND_RANGES, DEFAULT_BOUNDS, bound_ok

    return [Param(f.name, float(getattr(DEFAULT_BOUNDS, f.name)), _BOUND_DOCS[f.name], BOUND_RANGES[f.name][0],
                  (lambda name: lambda x: bound_ok(name, x))(f.name), read_only=read_only)
            for f in dataclasses.fields(DEFAULT_BOUNDS)]


def bounds_from(values: dict[str, Any]) -> Any:
    """The :class:`car_common.bounds.Bounds` of validated parameter values."""
    import dataclasses

    from car_common.bounds import Bounds

    return Bounds(**{f.name: float(values[f.name]) for f in dataclasses.fields(Bounds)})
