"""The error signal of many runs at once, for ``car sweep``'s rows (pure, numpy).

:func:`car_tools.compare.error_signal` of each run, with the work shared across the runs of a
chunk that follow the same reference: a trajectory's reference states
(:func:`car_tools.metrics.reference_states`, eqs. (21)-(24)) are sampled once per distinct
reference and time grid; a path's projections (:func:`car_tools.metrics.path_errors`: nearest point
with the previous arc length as hint, Sect. 2.3) are found for every run together, one vectorised
:meth:`car_control.reference.batch_path.BatchPath.locate` per sample time instead of one
:meth:`SampledPath.project` per run and sample. Same operations, so the same numbers
(test_sweep_metrics: equal to :func:`error_signal`). A goal's error is cheap and computed per run.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from car_tools.metrics import reference_states
from car_tools.steered_point import steered_xy


def run_errors(kind: str, references: Sequence[Any], arrays: Sequence[Mapping[str, np.ndarray]],
               wheelbases: Sequence[float], points: Sequence[str]) -> list[np.ndarray]:
    """The error (m, >= 0) of each row of each run at its steered point, as
    :func:`car_tools.compare.error_signal` (``kind``, ``references[i]``, ``wheelbases[i]``,
    ``points[i]``) gives it; runs holding the same reference object share its sampling."""
    from car_tools.compare import error_signal

    out: list[np.ndarray | None] = [None] * len(arrays)
    groups: dict[tuple, list[int]] = {}
    for i, a in enumerate(arrays):
        if kind in ("trajectory", "path"):
            groups.setdefault((id(references[i]), float(wheelbases[i]), points[i], len(a["t"])), []).append(i)
        else:
            out[i] = error_signal(a, kind, references[i], wheelbases[i], points[i])[0]
    for (_, wheelbase, point, _), idx in groups.items():
        reference = references[idx[0]]
        steered = [steered_xy(arrays[i]["x"], arrays[i]["y"], arrays[i]["theta"], wheelbase, point) for i in idx]
        if kind == "trajectory":
            ref = reference_states(reference, arrays[idx[0]]["t"], wheelbase)
            rx, ry = steered_xy(ref["x"], ref["y"], ref["theta"], wheelbase, point)
            for i, (sx, sy) in zip(idx, steered):
                if not np.array_equal(arrays[i]["t"], arrays[idx[0]]["t"]):
                    out[i] = error_signal(arrays[i], kind, reference, wheelbase, point)[0]
                else:
                    out[i] = np.hypot(sx - rx, sy - ry)
        else:
            xs = np.stack([sx for sx, _ in steered], axis=1)
            ys = np.stack([sy for _, sy in steered], axis=1)
            d = path_distances(xs, ys, reference)
            for j, i in enumerate(idx):
                out[i] = np.abs(d[:, j])
    return [e for e in out if e is not None]


def path_distances(xs: np.ndarray, ys: np.ndarray, path: Any) -> np.ndarray:
    """Signed distance ``d`` [T, N] (m) of the points ``xs``, ``ys`` [T, N] (N runs over T samples)
    to ``path``, each run's previous arc length as hint (:func:`car_tools.metrics.path_errors`);
    for a path with cusps (``path.segments``), that of the segment nearest in ``|d|``."""
    from car_control.reference.batch_path import BatchPath

    segments = getattr(path, "segments", None)
    if segments is not None:
        per = np.stack([path_distances(xs, ys, seg) for seg in segments])
        nearest = np.argmin(np.abs(per), axis=0)
        return np.take_along_axis(per, nearest[None], axis=0)[0]
    batch = BatchPath(path)
    steps, runs = xs.shape
    d = np.empty((steps, runs))
    hint = np.full(runs, math.nan)
    for k in range(steps):
        s, dk, *_ = batch.locate(xs[k], ys[k], hint)
        d[k] = dk
        hint = s
    return d
