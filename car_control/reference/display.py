"""A reference as a viewer draws it (pure): its polyline, and where the reference car is now.

Cheap whatever the run's length: a lazy trajectory (:class:`CurveTrajectory`, rebuilt from a
``reference_spec``) is drawn from its curve at ``max_points`` instants, never by evaluating its
table; an eager table (:class:`SampledTrajectory`, e.g. the head of the trajectory alone) from
its nodes; a path from its points.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np


def trajectory_polyline(trajectory: Any, max_points: int = 1000) -> tuple[list[float], list[float]]:
    """``(xs, ys)`` of a trajectory (m, in ``odom``), at most ``max_points`` points."""
    curve = getattr(trajectory, "curve", None)
    if curve is not None and hasattr(trajectory, "duration"):
        duration = float(trajectory.duration)
        n = max(2, int(max_points))
        xs, ys = [], []
        for s in np.linspace(0.0, duration, n).tolist() if duration > 0 else [0.0]:
            p = curve.sample(s)
            xs.append(float(p.x))
            ys.append(float(p.y))
        return xs, ys
    table = trajectory.columns()
    x, y = np.asarray(table["x"], dtype=float), np.asarray(table["y"], dtype=float)
    step = max(1, int(math.ceil(len(x) / max(2, int(max_points)))))
    idx = list(range(0, len(x), step))
    if idx and idx[-1] != len(x) - 1:
        idx.append(len(x) - 1)
    return x[idx].tolist(), y[idx].tolist()


def trajectory_point(trajectory: Any, t: float) -> tuple[float, float] | None:
    """Where the reference car is at absolute sim time ``t`` (s), held at the ends; None if it
    cannot be sampled or is not finite."""
    try:
        curve = getattr(trajectory, "curve", None)
        if curve is not None and hasattr(trajectory, "duration"):
            s = min(max(t - float(trajectory.start_time), 0.0), float(trajectory.duration))
            p = curve.sample(s)
        else:
            p = trajectory.sample(t)
        x, y = float(p.x), float(p.y)
    except Exception:  # noqa: BLE001 - a reference that cannot be sampled is simply not drawn
        return None
    return (x, y) if math.isfinite(x) and math.isfinite(y) else None


def path_polyline(xs: Sequence[float], ys: Sequence[float]) -> tuple[list[float], list[float]]:
    """A path's points as a polyline (the points themselves)."""
    return [float(v) for v in xs], [float(v) for v in ys]
