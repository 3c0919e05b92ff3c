"""Exact time derivatives of any order of a trajectory reference's flat output (pure).

The laws of a car towing N trailers take the last axle's trajectory with derivatives up to order
``N + 3`` (the (2, N + 4) chained form's Proposition 1 and the flatness reference,
:mod:`car_control.reference.trailer_flat`), beyond the third order a
:class:`~car_control.reference.types.FlatOutputSample` carries. They come from the curve itself
(:meth:`car_control.curves.Curve.derivatives_upto`: line, circle, sinusoid, eight), reached through
the reference object a strategy is given: a :class:`~car_control.reference.curve_trajectory.CurveTrajectory`
(``.curve``, ``.start_time``, ``.duration``; outside ``[start, start + duration]`` it holds its end
values, as its table does) or a curve used directly (curve time = sim time). Anything else is refused.
"""
from __future__ import annotations

from typing import Any


def output_derivatives(reference: Any, t: float, order: int) -> tuple[list[float], list[float], int]:
    """``([x_d, x_d', ..., x_d^(order)], [y_d, ...], direction)`` of ``reference`` at sim time ``t``
    (s): exact derivatives from its curve; ValueError naming what is missing otherwise."""
    curve = getattr(reference, "curve", None)
    if curve is not None and hasattr(reference, "start_time"):
        tc = t - float(reference.start_time)
        duration = float(getattr(reference, "duration", float("inf")))
        tc = min(max(tc, 0.0), duration)
    elif hasattr(reference, "derivatives_upto"):
        curve, tc = reference, t
    else:
        raise ValueError(f"the reference {type(reference).__name__} gives no curve with derivatives of order "
                         f"{order}: the trailer laws need a trajectory of curve line, circle, sinusoid or eight")
    if not getattr(curve, "has_derivatives_upto", False):
        raise ValueError(f"curve {getattr(curve, 'name', type(curve).__name__)!r} gives no derivatives of order "
                         f"{order}: the trailer laws need a trajectory of curve line, circle, sinusoid or eight")
    xs, ys = curve.derivatives_upto(tc, order)
    return xs, ys, int(curve.direction_at(tc))
