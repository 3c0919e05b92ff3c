"""The hitch-angle guard against jackknifing, shared by every trailer strategy (pure).

Seed notes ("Car with N on-axle trailers"): reversing is unstable and the chained form ends at
``|beta_i| = pi/2``, so every trailer law has the gain ``hitch_limit`` (rad, default 1.2, valid
``(0, pi/2)``): when some hitch angle ``beta_i = theta_{i-1} - theta_i`` has reached it and the
command would make ``|beta_i|`` grow, i.e. ``beta_i * beta_i' > 0`` with ``beta_i' = theta_{i-1}' -
theta_i'`` from the model (:func:`car_sim.trailers.trailer_dynamics`-equivalent rates, computed
here so ``car_control`` does not import ``car_sim``), the command becomes a stop, reported as guard
``hitch_limit``.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

from car_control.strategies.base import gain

#: Default hitch-angle limit (rad) of every trailer strategy.
DEFAULT_HITCH_LIMIT = 1.2


def hitch_limit_gain(default: float = DEFAULT_HITCH_LIMIT) -> Any:
    """The ``hitch_limit`` gain field every trailer strategy declares (rad, valid (0, pi/2))."""
    return gain(default, "hitch-angle limit: a command that would grow some |beta_i| >= this is "
                "replaced by a stop (guard hitch_limit), rad", minimum=0.0, maximum=0.5 * math.pi,
                exclusive_minimum=True, exclusive_maximum=True, unit="rad")


def heading_rates(state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float],
                  v1: float) -> list[float]:
    """``[theta', theta_1', ..., theta_N']`` (rad/s) under drive speed ``v1`` (m/s):
    ``theta' = v1 tan(phi)/l``, ``theta_i' = (v1/d_i) prod_{j<i} cos(beta_j) sin(beta_i)``."""
    theta, phi = state[2], state[3]
    rates = [v1 * math.tan(phi) / wheelbase]
    speed, previous = v1, theta
    for heading, length in zip(state[4:], trailer_lengths):
        beta = previous - heading
        rates.append(speed * math.sin(beta) / length)
        speed *= math.cos(beta)
        previous = heading
    return rates


def hitch_guard(state: Sequence[float], wheelbase: float, trailer_lengths: Sequence[float], limit: float,
                v1: float, v2: float) -> tuple[float, float, str]:
    """``(0, 0, "hitch_limit")`` if some ``|beta_i| >= limit`` would grow under ``(v1, v2)``
    (``beta_i beta_i' > 0``), else ``(v1, v2, "")``. ``limit`` in (0, pi/2) rad."""
    if not (math.isfinite(limit) and 0.0 < limit < 0.5 * math.pi):
        raise ValueError(f"hitch_limit must be in (0, pi/2) rad, got {limit!r}")
    if len(state) != 4 + len(trailer_lengths):
        raise ValueError(f"state of length {len(state)} for {len(trailer_lengths)} trailers")
    rates = heading_rates(state, wheelbase, trailer_lengths, v1)
    previous = state[2]
    for i, heading in enumerate(state[4:]):
        beta = math.atan2(math.sin(previous - heading), math.cos(previous - heading))
        if abs(beta) >= limit and beta * (rates[i] - rates[i + 1]) > 0.0:
            return 0.0, 0.0, "hitch_limit"
        previous = heading
    return v1, v2, ""
