"""Physical bounds of the input guard shared by every node and the headless runner (pure, no ROS).

design.md, "Time and stepping": commands beyond the physical bounds (speed, steering rate and
angle) and states or poses beyond the workspace are refused: dropped, counted and named on
``/diagnostics``, never integrated and never handed to a strategy. The defaults let every
chapter scenario run unchanged (their peaks: |v1| 36.3 m/s in Fig. 5, |v2| 34.2 rad/s in Fig. 5,
|phi| 1.471 rad, |x|, |y| 10 m), while refusing what no car does (1e300 m/s, x = 1e300 m).

Each check returns ``""`` when the value is acceptable, else a short reason key (also the suffix
of the ``dropped_<reason>`` diagnostics counter), so callers can count refusals by kind.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from car_common.parameters import Spec, problem, renamed, validate

#: Reason keys returned by the checks.
NON_FINITE = "non_finite"
SPEED_BOUND = "speed_bound"
STEERING_RATE_BOUND = "steering_rate_bound"
STEERING_ANGLE_BOUND = "steering_angle_bound"
WORKSPACE_BOUND = "workspace_bound"


@dataclass(frozen=True)
class Bounds:
    """What a real car-like robot can do, and where it can be. SI units."""

    max_speed: float = 50.0            # |v1|, m/s
    max_steering_rate: float = 100.0   # |v2| = |phi'|, rad/s
    max_steering_angle: float = 1.57   # |phi|, rad; must stay below pi/2, where tan(phi) in (4) blows up
    workspace: float = 1000.0          # |x|, |y| of any state, pose or reference point, m

    def validate(self) -> None:
        """Raise ValueError naming the first bad field and its valid range."""
        for spec in BOUND_SPECS:
            validate(spec, getattr(self, spec.name), label=spec.name)


#: The declaration of each field of :class:`Bounds` (range, unit, description): the checks below,
#: the nodes' parameters of the same names and their ``--help`` lines all come from it.
BOUND_SPECS: tuple[Spec, ...] = (
    Spec("max_speed", Bounds.max_speed, "Input guard: largest |v1| (drive velocity) of a command.", "m/s",
         minimum=0.0, exclusive_minimum=True, maximum=1e3),
    Spec("max_steering_rate", Bounds.max_steering_rate,
         "Input guard: largest |v2| (steering rate) of a command.", "rad/s",
         minimum=0.0, exclusive_minimum=True, maximum=1e4),
    Spec("max_steering_angle", Bounds.max_steering_angle,
         "Input guard: largest |phi| (steering angle) of a state or set-point; "
         "below pi/2, where tan(phi) in (4) blows up.", "rad",
         minimum=0.0, exclusive_minimum=True, maximum=math.pi / 2, exclusive_maximum=True),
    Spec("workspace", Bounds.workspace, "Input guard: largest |x|, |y| of a state, pose or reference point.", "m",
         minimum=0.0, exclusive_minimum=True, maximum=1e7),
)
_BOUND_SPEC = {spec.name: spec for spec in BOUND_SPECS}


def bound_ok(name: str, value: object) -> bool:
    """Whether ``value`` is a valid ``name`` field of :class:`Bounds`."""
    return not isinstance(value, bool) and not problem(_BOUND_SPEC[name], value)


def bound_specs(read_only: bool = True) -> list[Spec]:
    """The bounds as node parameters of the same names, defaults and valid ranges."""
    return [renamed(spec, spec.name, read_only=read_only) for spec in BOUND_SPECS]


def bounds_from(values: dict[str, Any]) -> Bounds:
    """The :class:`Bounds` of validated parameter values."""
    return Bounds(**{spec.name: float(values[spec.name]) for spec in BOUND_SPECS})


DEFAULT_BOUNDS = Bounds()


def _finite(*values: float) -> bool:
    try:
        return all(math.isfinite(v) for v in values)
    except TypeError:
        return False


def command_problem(bounds: Bounds, drive_velocity: float, steering_rate: float,
                    steering_angle: float | None = None) -> str:
    """Why a drive command (v1 m/s, v2 rad/s, optional steering-angle set-point rad) is refused."""
    values = (drive_velocity, steering_rate) if steering_angle is None else (drive_velocity, steering_rate,
                                                                              steering_angle)
    if not _finite(*values):
        return NON_FINITE
    if abs(drive_velocity) > bounds.max_speed:
        return SPEED_BOUND
    if abs(steering_rate) > bounds.max_steering_rate:
        return STEERING_RATE_BOUND
    if steering_angle is not None and abs(steering_angle) > bounds.max_steering_angle:
        return STEERING_ANGLE_BOUND
    return ""


def pose_problem(bounds: Bounds, x: float, y: float, theta: float) -> str:
    """Why a planar pose (m, m, rad) is refused: non-finite, or outside the workspace."""
    if not _finite(x, y, theta):
        return NON_FINITE
    if abs(x) > bounds.workspace or abs(y) > bounds.workspace:
        return WORKSPACE_BOUND
    return ""


def state_problem(bounds: Bounds, x: float, y: float, theta: float, phi: float) -> str:
    """Why a car state (x m, y m, theta rad, phi rad) is refused."""
    problem = pose_problem(bounds, x, y, theta)
    if problem:
        return problem
    if not _finite(phi):
        return NON_FINITE
    if abs(phi) > bounds.max_steering_angle:
        return STEERING_ANGLE_BOUND
    return ""


def saturate_command(bounds: Bounds, drive_velocity: float, steering_rate: float) -> tuple[float, float, str]:
    """``(v1, v2, what)``: the command clipped to the speed and steering-rate bounds; ``what`` names
    the bounds that acted (space separated, ``""`` if none). Inputs must be finite."""
    what = []
    if abs(drive_velocity) > bounds.max_speed:
        drive_velocity = math.copysign(bounds.max_speed, drive_velocity)
        what.append(SPEED_BOUND)
    if abs(steering_rate) > bounds.max_steering_rate:
        steering_rate = math.copysign(bounds.max_steering_rate, steering_rate)
        what.append(STEERING_RATE_BOUND)
    return drive_velocity, steering_rate, " ".join(what)


def reference_points_problem(bounds: Bounds, reference: Any) -> str:
    """'' when every point of a parsed reference lies in the workspace, else the refusal text.

    Duck-typed on what :mod:`car_control` builds: a goal (``x``, ``y``), a sampled trajectory or
    path (columns ``x``, ``y``), a path sequence (``segments``), and a lazy table (``extent_problem``,
    probed without evaluating it whole)."""
    if hasattr(reference, "extent_problem"):   # a lazy table (from a reference_spec): probe it
        return reference.extent_problem(bounds.workspace)
    parts = getattr(reference, "segments", None) or [reference]
    largest = 0.0
    for part in parts:
        for column in ("x", "y"):
            values = getattr(part, column, None)
            if values is None:
                continue
            column_values = np.abs(np.asarray(values, dtype=float)).ravel()
            if column_values.size:
                largest = max(largest, float(column_values.max()))
    if not largest <= bounds.workspace:
        return f"a point at |x| or |y| = {largest:g} m is outside the workspace (<= {bounds.workspace:g} m)"
    return ""
