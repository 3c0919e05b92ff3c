"""Plan, then track, for parking: the input-scaling path follower (58)-(59) that stops at the end.

:mod:`car_control.strategies.input_scaling_path_following` drives the projection along the path at
the constant speed ``u1 = path_speed`` (ds/dt, m/s) for ever: past the end of an open path it goes on
along the end tangent (:mod:`car_control.reference.path`), so it cannot park. This law is the same
feedback (59) on the same path chained form (15), segment by segment across cusps, with a speed
schedule on ``u1`` from the arc length ``r = s_end - s`` (m) left on the current segment::

    u1 = path_speed * min(1, max(min_speed_fraction, r / slow_distance))    (segments before a cusp)
    u1 = path_speed * clamp(r / slow_distance, -1, 1)                         (last segment)

Before a cusp the floor keeps the projection moving so it passes the segment's end and the follower
switches to the next segment (where the same u1 > 0 reverses the car, theta_p near pi). On the last
segment ``ds/dt = (path_speed / slow_distance) (s_end - s)`` near the end, so ``s -> s_end``
exponentially with time constant ``slow_distance / path_speed`` (s), and v1, v2 (both proportional to
u1 in (15)) go to zero: the car comes to rest at the path's end, the goal of a Reeds-Shepp plan
(:mod:`car_control.reference.reeds_shepp`). The lateral and heading errors decay with arc length as in
(57) (poles at the roots of s^3 + k3 s^2 + k2 s + k1 per metre), so they are the follower's errors
at the point where the car slows down, times what the last ``slow_distance`` metres remove.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from car_control.reference.path import PathSequence
from car_control.strategies.base import State, StrategyOutput, gain
from car_control.strategies.input_scaling_path_following import InputScalingGains, InputScalingPathFollowing


@dataclass(frozen=True)
class InputScalingParkingGains(InputScalingGains):
    slow_distance: float = gain(0.5, "arc length left on a segment below which u1 falls in proportion, m",
                                minimum=0.0, exclusive_minimum=True)
    min_speed_fraction: float = gain(0.1, "floor of u1 / path_speed before a cusp (the car passes the "
                                     "segment's end)", minimum=0.0, maximum=1.0, exclusive_minimum=True)


class InputScalingPathParking(InputScalingPathFollowing):
    """(58)-(59) with u1 scheduled by the arc length left, to rest at the path's end."""

    name = "input_scaling_path_parking"
    Gains = InputScalingParkingGains

    def scheduled_speed(self, reference: Any) -> float:
        """u1 (m/s) from the follower's last projection (its segment and s, m)."""
        g = self.gains
        tracker = self._tracker
        segments = reference.segments if isinstance(reference, PathSequence) else [reference]
        if tracker.hint_s is None or tracker._path is not reference:
            return g.path_speed
        index = min(tracker.segment, len(segments) - 1)
        seg = segments[index]
        if g.path_speed >= 0:
            remaining, last = seg.s[-1] - tracker.hint_s, index == len(segments) - 1
        else:
            remaining, last = tracker.hint_s - seg.s[0], index == 0
        fraction = remaining / g.slow_distance
        if last:
            fraction = max(-1.0, min(1.0, fraction))
        else:
            fraction = min(1.0, max(g.min_speed_fraction, fraction))
        return g.path_speed * fraction

    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        base = self.gains
        u1 = self.scheduled_speed(reference)
        self.gains = dataclasses.replace(base, path_speed=u1)
        try:
            out = super().command(t, state, reference)
        finally:
            self.gains = base
        return out

    # --------------------------------------------------------------- batch (numpy, N runs)
    def batch_scheduled_speed(self, references: Any) -> np.ndarray:
        """:meth:`scheduled_speed` per run, from each run's segment and last projection (m/s)."""
        g = self.gains
        tracker = self.batch_tracker()
        tracker.bind(references)
        start, end, index, count = tracker.bounds()
        hint = tracker.hint_s
        if g.path_speed >= 0:
            remaining, last = end - hint, index == count - 1
        else:
            remaining, last = hint - start, index == 0
        fraction = remaining / g.slow_distance
        fraction = np.where(last, np.maximum(-1.0, np.minimum(1.0, fraction)),
                            np.minimum(1.0, np.maximum(g.min_speed_fraction, fraction)))
        return np.where(np.isnan(hint), g.path_speed, g.path_speed * fraction)

    def batch_command(self, t: float, states: np.ndarray, references: Any
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """:meth:`command` for N runs at once: u1 scheduled per run (:meth:`batch_scheduled_speed`),
        then (58)-(59) on (15) segment by segment (:meth:`batch_follow`). Returns ``(v1, v2, guards)``."""
        return self.batch_follow(states, references, self.batch_scheduled_speed(references))


STRATEGY = InputScalingPathParking
