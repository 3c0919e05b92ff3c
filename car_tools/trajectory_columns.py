"""The trailer, reference and error columns of ``trajectory.csv``, after the run's own columns (pure, numpy).

The first seven columns (:data:`car_tools.report.COLUMNS`: t, x, y, theta, phi, v1, v2) are the
run's state and inputs. A car towing N trailers (``vehicle.trailers``) adds, right after them,
``theta_1..theta_N`` (rad, unwrapped): the trailer headings the controller was given (the measured
car heading minus the exact hitch angles, :func:`car_common.trailer_geometry.trailer_headings_from_hitches`);
without trailers there are none, and the file is as before. Then, per kind of reference, from the
arrays the analysis already computed (:mod:`car_tools.metrics`), so writing them costs no second pass
(for a strategy whose ``steered_point`` is ``last_trailer_axle`` the "actual" pose in every error
below, and the reference pose ``x_d, y_d, theta_d``, are the last trailer's axle midpoint and
heading, :func:`car_tools.steered_point.at_last_axle`; ``phi_d, v1_d, v2_d`` are then the towing
car's, from the flatness reference of the car with trailers,
:func:`car_tools.metrics.trailer_reference_states`):

- trajectory: the reference car state of (21)-(24) ``x_d, y_d`` (m), ``theta_d, phi_d`` (rad),
  the feedforward ``v1_d`` (m/s), ``v2_d`` (rad/s), and the errors reference minus actual
  (the chapter's x~ = x_d - x) ``e_x, e_y`` (m), ``e_theta`` (rad, wrapped), ``e_phi`` (rad) and
  ``e_xy = hypot(e_x, e_y)`` (m);
- path: the path coordinates (Sect. 2.3) of the steered point (the rear axle, or the front axle
  for Stanley, as in ``metrics.json``): ``s`` (m, arc length of its projection; for a path with
  cusps measured from the start of the first segment along the segments), ``d`` (m, signed
  distance, left positive) and ``theta_p = theta - theta_t`` (rad, wrapped);
- goal: the car's pose in the goal's frame, i.e. the goal error (all zero at the goal):
  ``x_g, y_g`` (m), ``theta_g`` (rad, wrapped), ``phi_g`` (rad) and ``dist_g = hypot(x_g, y_g)`` (m).

A run without a scenario (``car report`` of a bag without one) has none of them.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from car_common.frames import wrap_angle
from car_control.reference.kinds import ReferenceKind, reference_kind
from car_tools.steered_point import trailer_count

#: The extra columns of each kind of reference, in file order.
KIND_COLUMNS: Mapping[ReferenceKind, tuple[str, ...]] = {
    ReferenceKind.TRAJECTORY: ("x_d", "y_d", "theta_d", "phi_d", "v1_d", "v2_d",
                               "e_x", "e_y", "e_theta", "e_phi", "e_xy"),
    ReferenceKind.PATH: ("s", "d", "theta_p"),
    ReferenceKind.GOAL: ("x_g", "y_g", "theta_g", "phi_g", "dist_g"),
}


def trailer_columns(arrays: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """``theta_1..theta_N`` of a run's arrays (empty for the car alone), in order."""
    names = [f"theta_{i}" for i in range(1, trailer_count(arrays) + 1)]
    return {name: np.asarray(arrays[name], dtype=float) for name in names}


def trailer_metrics(arrays: Mapping[str, Any], trailers: Any) -> dict[str, Any]:
    """What a run with trailers says about its hitches: the peak |beta_i| (rad) of each hitch
    angle beta_i = theta_{i-1} - theta_i over the run, with its time, and whether any reached pi/2
    (``jackknifed``), from the columns ``theta_1..theta_N``."""
    t = np.asarray(arrays["t"], dtype=float)
    previous = np.asarray(arrays["theta"], dtype=float)
    peaks = []
    for i in range(1, len(trailers) + 1):
        heading = np.asarray(arrays[f"theta_{i}"], dtype=float)
        beta = np.abs(wrap_angle(previous - heading))
        k = int(np.argmax(beta))
        peaks.append({"value": float(beta[k]), "t": float(t[k])})
        previous = heading
    return {"lengths": [float(d) for d in trailers], "max_abs_hitch": peaks,
            "jackknifed": bool(any(p["value"] >= 0.5 * np.pi for p in peaks))}


def extra_columns(plot: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The extra columns of a run from the figure inputs of its analysis
    (:func:`car_tools.report.analyse`: ``kind``, ``ref_states``, ``err``, and for a path ``s``);
    empty without a kind."""
    if plot.get("kind") is None:
        return {}
    kind = reference_kind(plot["kind"])
    err = plot["err"]
    if kind is ReferenceKind.TRAJECTORY:
        ref = plot["ref_states"]
        values = [ref["x"], ref["y"], ref["theta"], ref["phi"], ref["v1"], ref["v2"],
                  err["x"], err["y"], err["theta"], err["phi"], err["cartesian"]]
    elif kind is ReferenceKind.PATH:
        values = [plot["s"], err["d"], err["theta_p"]]
    else:
        values = [err["x"], err["y"], err["theta"], err["phi"], err["cartesian"]]
    return dict(zip(KIND_COLUMNS[kind], (np.asarray(v, dtype=float) for v in values)))


def path_coordinates(arrays: Mapping[str, np.ndarray], path: Any) -> dict[str, np.ndarray]:
    """``s, d, theta_p`` of each row's (x, y, theta) on ``path``, exactly as
    :func:`car_tools.metrics.path_errors` computes ``d`` and ``theta_p`` (same projections, the
    previous ``s`` as hint; for a path with cusps the nearest segment by |d|), keeping ``s``: the
    arc length of the projection, for a path with cusps plus the lengths of the segments before."""
    segments = getattr(path, "segments", None)
    if segments is not None:
        per = [path_coordinates(arrays, seg) for seg in segments]
        offsets = np.concatenate([[0.0], np.cumsum([seg.length for seg in segments])[:-1]])
        d = np.vstack([p["d"] for p in per])
        nearest = np.argmin(np.abs(d), axis=0)
        cols = np.arange(d.shape[1])
        starts = np.array([seg.s[0] for seg in segments], dtype=float)
        s = np.vstack([p["s"] for p in per])[nearest, cols] - starts[nearest] + offsets[nearest]
        return {"s": s, "d": d[nearest, cols], "theta_p": np.vstack([p["theta_p"] for p in per])[nearest, cols]}
    xs, ys = arrays["x"].tolist(), arrays["y"].tolist()
    n = len(xs)
    s, d, theta_t = [0.0] * n, [0.0] * n, [0.0] * n
    hint = None
    project = path.project
    for i, (x, y) in enumerate(zip(xs, ys)):
        p = project(x, y, hint)
        hint = s[i] = _field(p, "s", 0)
        d[i] = _field(p, "d", 1)
        theta_t[i] = _field(p, "theta_t", 2)
    return {"s": np.asarray(s, dtype=float), "d": np.asarray(d, dtype=float),
            "theta_p": wrap_angle(arrays["theta"] - np.asarray(theta_t, dtype=float))}


def _field(projection: Any, name: str, index: int) -> float:
    if hasattr(projection, name):
        return float(getattr(projection, name))
    return float(projection[index])
