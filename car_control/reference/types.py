"""What a strategy is given to follow (pure data types).

Three kinds of reference, as in the chapter's three motion tasks (Fig. 1); the kinds themselves and
what each one is built from and travels as are in :mod:`car_control.reference.kinds`:

- ``trajectory``: a time-parameterised flat output (x_d(t), y_d(t)) of the rear-axle midpoint,
  with derivatives up to third order (Sect. 3.1). Any object with ``sample(t)`` works
  (:class:`Trajectory`).
- ``path``: a geometric path, see :mod:`car_control.reference.path`.
- ``goal``: a pose to park at (point stabilisation, Sect. 4), a :class:`Goal`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, TypeAlias, Union

if TYPE_CHECKING:  # for the aliases only: the path module needs numpy
    from car_control.reference.path import PathSequence, SampledPath


@dataclass(frozen=True)
class FlatOutputSample:
    """The flat output and its time derivatives at one instant (SI units).

    ``direction`` is +1 for forward motion, -1 for backward (the sign of v in (21)).
    """

    x: float
    y: float
    dx: float
    dy: float
    ddx: float
    ddy: float
    dddx: float
    dddy: float
    direction: int = 1

    def is_finite(self) -> bool:
        return all(math.isfinite(v) for v in (self.x, self.y, self.dx, self.dy,
                                               self.ddx, self.ddy, self.dddx, self.dddy))


class Trajectory(Protocol):
    """A reference trajectory: ``sample(t)`` for any sim time ``t`` (s).

    Before ``start_time`` and after ``start_time + duration`` it holds its end samples.
    """

    start_time: float
    duration: float

    def sample(self, t: float) -> FlatOutputSample: ...


@dataclass(frozen=True)
class Goal:
    """A pose to stabilise at: position (m) and heading (rad) in the odom frame."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def is_finite(self) -> bool:
        return all(math.isfinite(v) for v in (self.x, self.y, self.theta))


#: A path reference (kind path): one smooth segment, or segments split at cusps.
PathReference: TypeAlias = Union["SampledPath", "PathSequence"]
#: What a strategy is given to follow, by kind: a :class:`Trajectory` (trajectory), a
#: :data:`PathReference` (path) or a :class:`Goal` (goal).
Reference: TypeAlias = Union[Trajectory, PathReference, Goal]
