"""The hitch-angle guard against jackknifing, shared by every trailer strategy (pure).

Seed notes ("Car with N on-axle trailers"): reversing is unstable and the chained form ends at
``|beta_i| = pi/2``, so every trailer law has the gain ``hitch_limit`` (rad, default 1.2, valid
``(0, pi/2)``): when some hitch angle ``beta_i = theta_{i-1} - theta_i`` has reached it and the
command would make ``|beta_i|`` grow, i.e. ``beta_i * beta_i' > 0`` with ``beta_i' = theta_{i-1}' -
theta_i'`` from the model (:func:`car_sim.trailers.trailer_dynamics`-equivalent rates, computed
shared with the model in :mod:`car_common.trailer_geometry`), the command becomes a stop, reported as
guard ``hitch_limit``.

A stop alone never ends (the state does not change, so the law asks for the same command again):
:class:`HitchGuard`, which every trailer law holds, recovers instead. Once the limit is hit it drives
forward, the direction in which on-axle trailers straighten (``beta_i' = -(v/d_i) sin(beta_i)`` for a
straight car), at :data:`RECOVERY_SPEED` with the steering brought back to zero
(``v2 = -RECOVERY_STEERING_GAIN phi``), until every ``|beta_i|`` is :data:`RELEASE_MARGIN` below the
limit (at most half the limit); then the law has the wheels again. Guard ``hitch_limit`` on every
step of a recovery.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

from car_common.frames import wrap_angle_atan2
from car_common.trailer_geometry import heading_rates as trailer_heading_rates
from car_common.trailer_geometry import hitch_angles
from car_control.strategies.base import StrategyOutput, gain
from car_control.trailer_chained import ChainedDomainError, ChainedPoint, OutputFrame, chained_point, chained_problem

#: Default hitch-angle limit (rad) of every trailer strategy.
DEFAULT_HITCH_LIMIT = 1.2
#: Recovery from the hitch limit: forward speed (m/s), steering gain (1/s) and how far below the limit
#: every hitch angle must be before the law takes over again (rad).
RECOVERY_SPEED = 0.2
RECOVERY_STEERING_GAIN = 5.0
RELEASE_MARGIN = 0.1


def hitch_limit_gain(default: float = DEFAULT_HITCH_LIMIT) -> Any:
    """The ``hitch_limit`` gain field every trailer strategy declares (rad, valid (0, pi/2))."""
    return gain(default, "hitch-angle limit: a command that would grow some |beta_i| >= this is replaced "
                "by a recovery, forward with the steering straightened (guard hitch_limit), rad",
                minimum=0.0, maximum=0.5 * math.pi,
                exclusive_minimum=True, exclusive_maximum=True, unit="rad")


def heading_rates(state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float],
                  v1: float) -> list[float]:
    """``[theta', theta_1', ..., theta_N']`` (rad/s) of ``state`` under drive speed ``v1`` (m/s)
    (:func:`car_common.trailer_geometry.heading_rates`, the model's own)."""
    return trailer_heading_rates(state[2], state[3], state[4:], v1, wheelbase, trailer_lengths)


def hitch_guard(state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float], limit: float,
                v1: float, v2: float) -> tuple[float, float, str]:
    """``(0, 0, "hitch_limit")`` if some ``|beta_i| >= limit`` would grow under ``(v1, v2)``
    (``beta_i beta_i' > 0``), else ``(v1, v2, "")``. ``limit`` in (0, pi/2) rad."""
    if not (math.isfinite(limit) and 0.0 < limit < 0.5 * math.pi):
        raise ValueError(f"hitch_limit must be in (0, pi/2) rad, got {limit!r}")
    if len(state) != 4 + len(trailer_lengths):
        raise ValueError(f"state of length {len(state)} for {len(trailer_lengths)} trailers")
    rates = heading_rates(state, wheelbase, trailer_lengths, v1)
    for i, beta in enumerate(hitch_angles(state[2], state[4:])):
        beta = wrap_angle_atan2(beta)
        if abs(beta) >= limit and beta * (rates[i] - rates[i + 1]) > 0.0:
            return 0.0, 0.0, "hitch_limit"
    return v1, v2, ""


def max_abs_hitch(state: Sequence[float]) -> float:
    """The largest ``|beta_i|`` (rad, wrapped) of ``state = (x, y, theta, phi, theta_1..theta_N)``."""
    return max((abs(wrap_angle_atan2(b)) for b in hitch_angles(state[2], state[4:])), default=0.0)


class HitchGuard:
    """:func:`hitch_guard` with a recovery (module docstring): once the limit is hit, drive forward
    with the steering straightened until every hitch angle is back below ``limit - release``."""

    def __init__(self, limit: float) -> None:
        if not (math.isfinite(limit) and 0.0 < limit < 0.5 * math.pi):
            raise ValueError(f"hitch_limit must be in (0, pi/2) rad, got {limit!r}")
        self.limit = float(limit)
        self.release = min(RELEASE_MARGIN, 0.5 * self.limit)
        self.active = False
        self.recoveries = 0

    def reset(self) -> None:
        self.active = False

    def apply(self, state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float],
              v1: float, v2: float) -> tuple[float, float, str]:
        """``(v1, v2, "")`` (the law's command), or the recovery command and ``"hitch_limit"``."""
        if self.active and max_abs_hitch(state) <= self.limit - self.release:
            self.active = False
        if not self.active:
            _, _, guard = hitch_guard(state, wheelbase, trailer_lengths, self.limit, v1, v2)
            if not guard:
                return v1, v2, ""
            self.active = True
            self.recoveries += 1
        return RECOVERY_SPEED, -RECOVERY_STEERING_GAIN * state[3], "hitch_limit"

    def recover(self, state: Sequence[float]) -> tuple[float, float]:
        """Start (or go on with) a recovery whatever the law asks: the recovery command."""
        if not self.active:
            self.active = True
            self.recoveries += 1
        return RECOVERY_SPEED, -RECOVERY_STEERING_GAIN * state[3]


def chained_or_stop(state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float],
                    frame: OutputFrame, margin: float, hitch: HitchGuard
                    ) -> tuple[ChainedPoint | None, StrategyOutput | None]:
    """``(point, None)`` inside the chained form's domain (:func:`chained_problem` with ``margin``,
    rad), else ``(None, output)``: a stop with guard ``chained_domain``, or, when a hitch angle is
    what is out (``hitch_<i>``), the recovery of ``hitch`` (guard ``chained_domain hitch_limit``), which
    straightens the train and so brings it back into the domain."""
    problem = chained_problem(state, wheelbase, trailer_lengths, frame, margin)
    if not problem:
        try:
            return chained_point(state, wheelbase, trailer_lengths, frame), None
        except ChainedDomainError as exc:
            problem = str(exc)
    if problem.startswith("hitch_"):
        v1, v2 = hitch.recover(state)
        return None, StrategyOutput(v1, v2, {"chained_problem": problem}, guard="chained_domain hitch_limit")
    return None, StrategyOutput(0.0, 0.0, {"chained_problem": problem}, guard="chained_domain")
