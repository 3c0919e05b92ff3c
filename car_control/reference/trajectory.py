"""The table form of a trajectory (pure): what a ``reference_trajectory`` message carries.

:class:`SampledTrajectory` holds the samples of a flat output at given times (with theta and its
rates, (22)) and interpolates between them; the controller samples a received
``reference_trajectory`` with it. :class:`car_control.reference.curve_trajectory.CurveTrajectory`
is the same table of a curve, evaluated lazily, sample for sample identical.
"""
from __future__ import annotations

import bisect
import math
from typing import Any, Sequence

import numpy as np

from car_common.frames import wrap_angle_atan2
from car_control.reference.flat_output import ZERO_SPEED, ReferenceSample

_COLUMNS = ("x", "y", "theta", "dx", "dy", "dtheta", "ddx", "ddy", "ddtheta")


def table_sample(vals: Sequence[float], dddx: float, dddy: float, declared_direction: int) -> ReferenceSample:
    """The sample of a table row ``vals`` (x, y, theta, dx, dy, dtheta, ddx, ddy, ddtheta) with its
    third derivatives: the direction is the sign of the velocity along the heading where the table
    moves, else the declared one."""
    x, y, theta, dx, dy, _dth, ddx, ddy, _ddth = vals
    along = dx * math.cos(theta) + dy * math.sin(theta)
    direction = declared_direction
    if abs(along) > ZERO_SPEED:
        direction = 1 if along > 0 else -1
    return ReferenceSample(x, y, dx, dy, ddx, ddy, dddx, dddy, direction=direction, theta=theta)

class SampledTrajectory:
    """A trajectory as a table of samples at times ``start_time_ns + times_ns[i]``.

    Columns (numpy float64 arrays): x, y (m), theta (rad, (22)), dx, dy (m/s), dtheta (rad/s),
    ddx, ddy (m/s^2), ddtheta (rad/s^2); ``times_ns`` int64 nanoseconds from the start (strictly
    increasing, first 0 not required); ``start_time_ns`` (int, sim time of ``times_ns == 0``),
    ``direction`` (+1/-1, the trajectory's declared direction).

    :meth:`sample` takes ABSOLUTE sim time ``t`` (s): ``k = round(t 1e9) - start_time_ns``; at a
    node it returns exactly the table values; between nodes it interpolates linearly (theta along
    the shorter arc); outside the table it holds the end samples. The third derivatives are central
    differences of (ddx, ddy) over the neighbouring nodes (one-sided at the ends), interpolated the
    same way. Where the table's speed is nonzero the sample's direction is the sign of the velocity
    along the heading, otherwise the declared ``direction``; the sample also carries ``theta``.
    """

    def __init__(self, times_ns: Any, x: Any, y: Any, theta: Any, dx: Any, dy: Any, dtheta: Any,
                 ddx: Any, ddy: Any, ddtheta: Any, start_time_ns: int = 0, direction: int = 1):
        times = np.asarray(times_ns)
        if times.ndim != 1 or times.size < 1:
            raise ValueError("times_ns must be a non-empty 1-D array of nanoseconds")
        if not np.issubdtype(times.dtype, np.integer):
            if not np.all(np.isfinite(times.astype(float))) or np.any(times != np.round(times)):
                raise ValueError("times_ns must be integers (nanoseconds)")
        self.times_ns = times.astype(np.int64)
        if self.times_ns.size > 1 and np.any(np.diff(self.times_ns) <= 0):
            raise ValueError("times_ns must be strictly increasing")
        cols = {}
        for name, value in zip(_COLUMNS, (x, y, theta, dx, dy, dtheta, ddx, ddy, ddtheta)):
            arr = np.asarray(value, dtype=np.float64)
            if arr.shape != self.times_ns.shape:
                raise ValueError(f"column {name} has {arr.size} values, times_ns has {self.times_ns.size}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"column {name} must be all finite")
            cols[name] = arr
            setattr(self, name, arr)
        if direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {direction!r}")
        self.direction = int(direction)
        self.start_time_ns = int(start_time_ns)
        self.start_time = self.start_time_ns * 1e-9
        self.duration = float(self.times_ns[-1] - self.times_ns[0]) * 1e-9 if self.times_ns.size > 1 else 0.0
        # Plain Python lists for fast scalar access in sample().
        self._t = [int(v) for v in self.times_ns]
        self._cols = [cols[name].tolist() for name in _COLUMNS]
        self._dddx = self._central_difference(cols["ddx"])
        self._dddy = self._central_difference(cols["ddy"])

    def _central_difference(self, values: np.ndarray) -> list[float]:
        n = values.size
        if n < 2:
            return [0.0] * n
        t = self.times_ns.astype(np.float64) * 1e-9
        out = np.empty(n)
        out[1:-1] = (values[2:] - values[:-2]) / (t[2:] - t[:-2])
        out[0] = (values[1] - values[0]) / (t[1] - t[0])
        out[-1] = (values[-1] - values[-2]) / (t[-1] - t[-2])
        return out.tolist()

    @classmethod
    def from_curve(cls, curve: Any, start_time: float, duration: float, sample_period: float,
                   wheelbase: float) -> "SampledTrajectory":
        """The whole table of ``curve`` (curve time 0 at sim time ``start_time``) sampled every
        ``sample_period`` s over ``[0, duration]`` (the last node exactly at ``duration``): the
        eager form of :class:`~car_control.reference.curve_trajectory.CurveTrajectory`, whose nodes it
        takes (same values, bit for bit)."""
        from car_control.reference.curve_trajectory import CurveTrajectory  # it imports this module

        lazy = CurveTrajectory(curve, start_time, duration, sample_period, wheelbase)
        return lazy.window(0, len(lazy))

    def __len__(self) -> int:
        return len(self._t)

    @property
    def end_time_ns(self) -> int:
        """Sim time of the last node, ns."""
        return self.start_time_ns + self._t[-1]

    def sample(self, t: float) -> ReferenceSample:
        """The flat output at ABSOLUTE sim time ``t`` (s); see the class docstring."""
        k = int(round(t * 1e9)) - self.start_time_ns
        times = self._t
        c = self._cols
        i = bisect.bisect_right(times, k) - 1
        if i < 0 or i >= len(times) - 1 or k == times[i]:
            i = 0 if i < 0 else i
            vals = [col[i] for col in c]
            dddx, dddy = self._dddx[i], self._dddy[i]
        else:
            f = (k - times[i]) / (times[i + 1] - times[i])
            vals = [col[i] + f * (col[i + 1] - col[i]) for col in c]
            vals[2] = c[2][i] + f * wrap_angle_atan2(c[2][i + 1] - c[2][i])
            dddx = self._dddx[i] + f * (self._dddx[i + 1] - self._dddx[i])
            dddy = self._dddy[i] + f * (self._dddy[i + 1] - self._dddy[i])
        return table_sample(vals, dddx, dddy, self.direction)

    def columns(self) -> dict[str, np.ndarray]:
        """The table: times_ns and every column, by name."""
        out = {"times_ns": self.times_ns}
        out.update({name: getattr(self, name) for name in _COLUMNS})
        return out

