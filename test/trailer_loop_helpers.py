"""The closed loop of the trailer strategy tests: car_sim.trailers.trailer_rk4 driven by a strategy.

Each step holds :meth:`Strategy.safe_command` for ``dt`` s (zero-order hold, as the runs do) and
integrates the N-trailer model with ``substeps`` RK4 steps; no runner, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from car_common.trailer_geometry import hitch_angles, last_axle
from car_sim.trailers import trailer_rk4


@dataclass
class TrailerRun:
    """One closed-loop run: times (s), states [steps + 1, 4 + N], commands and guard tokens per step."""

    t: np.ndarray
    states: np.ndarray
    v1: np.ndarray
    v2: np.ndarray
    guards: list[str] = field(default_factory=list)
    outputs: list[Any] = field(default_factory=list)

    @property
    def final(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.states[-1])

    def max_hitch(self, lengths: Sequence[float]) -> float:
        """Largest |beta_i| over the run (rad)."""
        return max(max(abs(b) for b in hitch_angles(s[2], tuple(s[4:]))) for s in self.states)

    def last_axle_poses(self, lengths: Sequence[float]) -> np.ndarray:
        """(x_N, y_N, theta_N) per state."""
        return np.array([last_axle(tuple(s), lengths) for s in self.states])

    def guard_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for g in self.guards:
            for token in g.split():
                counts[token] = counts.get(token, 0) + 1
        return counts


def trailer_closed_loop(strategy: Any, wheelbase: float, lengths: Sequence[float], initial: Sequence[float],
                        reference: Any, duration: float, dt: float = 0.01, substeps: int = 4,
                        keep_outputs: bool = False) -> TrailerRun:
    """Run ``strategy`` (with ``uses_trailers``) on the car of ``wheelbase`` towing ``lengths`` from
    ``initial`` for ``duration`` s at control period ``dt`` s (``t = k dt``)."""
    steps = int(round(duration / dt))
    q = tuple(float(v) for v in initial)
    states, v1s, v2s, guards, outputs = [q], [], [], [], []
    for k in range(steps):
        out = strategy.safe_command(k * dt, q, reference)
        v1s.append(out.drive_velocity)
        v2s.append(out.steering_rate)
        guards.append(out.guard)
        if keep_outputs:
            outputs.append(out)
        q = trailer_rk4(q, out.drive_velocity, out.steering_rate, wheelbase, lengths, dt, substeps)
        if not all(math.isfinite(v) for v in q):
            raise AssertionError(f"state not finite at t = {(k + 1) * dt}: {q}")
        states.append(q)
    return TrailerRun(np.arange(steps + 1) * dt, np.array(states), np.array(v1s), np.array(v2s), guards, outputs)


def first_time_within(t: np.ndarray, error: np.ndarray, tolerance: float) -> float:
    """The first time after which ``error`` stays below ``tolerance`` (nan if it never does)."""
    bad = np.nonzero(np.asarray(error) >= tolerance)[0]
    if len(bad) == 0:
        return float(t[0])
    if bad[-1] + 1 >= len(t):
        return math.nan
    return float(t[bad[-1] + 1])
