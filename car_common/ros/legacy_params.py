"""The planner's old parameter table helpers (``Param`` with a hand-written range beside a check).

Kept only until ``car_control/nodes/planner_node.py`` declares its table with
:class:`car_common.parameters.Spec` like every other node (see :mod:`car_common.ros.params`);
then delete this module.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from rcl_interfaces.msg import ParameterDescriptor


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
