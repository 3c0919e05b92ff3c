"""Metrics of one run, from its trajectory arrays and its reference (numpy, JSON-friendly output).

The arrays are those of ``trajectory.csv``: ``t`` (s), ``x``, ``y`` (m), ``theta`` (rad, unwrapped),
``phi`` (rad), ``v1`` (m/s) and ``v2`` (rad/s), where row k's inputs are the command computed from
row k's state and applied over the following control period.

- trajectory references: errors ``x_d - x`` etc. (the chapter's ``x~ = x_d - x``, Sect. 3) against
  the reference car state of (21)-(24), peaks, time to converge, final and RMS errors, largest
  inputs, and how far the inputs stay from the feedforward ``(v_d1, v_d2)`` once converged;
- goals: errors in the goal's frame, final errors, times to enter tolerances, sign changes of v1;
- paths: distance to the path.

:data:`KIND_METRICS` is the tools' part of the table of reference kinds
(:data:`car_control.reference.kinds.REFERENCE_KINDS`): for each kind, how a run is analysed (its
metrics and the inputs of its figures, :func:`analyse_run`) and summed up in one line
(:func:`summary_line`); the figures are keyed the same way in :data:`car_tools.figures.KIND_FIGURES`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from car_common.frames import wrap_angle
from car_control.reference.kinds import KIND_NAMES, ReferenceKind, reference_kind
from car_tools.steered_point import steered_xy

#: Cartesian error below which a tracking run counts as converged, m.
CONVERGED_M = 0.01
#: Goal tolerances (position m, angles rad) for which the entry time is reported.
GOAL_TOLERANCES = ((0.05, 0.02), (0.01, 0.01), (0.001, 0.001))
#: Bands (m or rad) for which the per-component settle times of goal runs are reported.
SETTLE_BANDS = (1e-1, 1e-2, 1e-3)


# -- helpers -------------------------------------------------------------------------------------
def json_safe(value: Any) -> Any:
    """``value`` with numpy scalars/arrays turned into Python ones and non-finite floats into None."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def settle_time(t: np.ndarray, ok: np.ndarray) -> float | None:
    """First time from which ``ok`` holds to the end of the run; None if it does not hold at the end."""
    bad = np.nonzero(~ok)[0]
    if bad.size == 0:
        return float(t[0])
    last = int(bad[-1])
    if last == t.size - 1:
        return None
    return float(t[last + 1])


def peak(t: np.ndarray, values: np.ndarray) -> dict[str, float]:
    """Largest |value| and when it happens."""
    i = int(np.argmax(np.abs(values)))
    return {"value": float(abs(values[i])), "time": float(t[i])}


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if values.size else float("nan")


def overshoot_peak(values: np.ndarray) -> float:
    """Largest |value| once ``values`` has first changed sign (0 if it never does): the transient
    peak of an error that starts away from zero, not counting its initial value."""
    s = np.sign(values)
    nz = np.nonzero(s)[0]
    if nz.size == 0:
        return 0.0
    first = s[nz[0]]
    cross = np.nonzero(s[nz[0]:] == -first)[0]
    if cross.size == 0:
        return 0.0
    return float(np.max(np.abs(values[nz[0] + cross[0]:])))


def sign_changes(t: np.ndarray, values: np.ndarray, threshold: float) -> list[list[float]]:
    """Intervals ``[t_a, t_b]`` (s) in which ``values`` changes sign, ignoring |values| <= threshold:
    ``t_a`` is the last sample of the old sign, ``t_b`` the first of the new one."""
    idx = np.nonzero(np.abs(values) > threshold)[0]
    if idx.size < 2:
        return []
    s = np.sign(values[idx])
    ch = np.nonzero(s[1:] != s[:-1])[0]
    return [[float(t[idx[i]]), float(t[idx[i + 1]])] for i in ch]


def input_summary(arrays: Mapping[str, np.ndarray]) -> dict[str, Any]:
    t = arrays["t"]
    return {"max_abs_v1": peak(t, arrays["v1"]), "max_abs_v2": peak(t, arrays["v2"]),
            "rms_v1": rms(arrays["v1"]), "rms_v2": rms(arrays["v2"])}


# -- trajectory tracking -------------------------------------------------------------------------
def reference_states(reference: Any, t: np.ndarray, wheelbase: float) -> dict[str, np.ndarray]:
    """The reference car state ``(x_d, y_d, theta_d, phi_d)`` and feedforward ``(v_d1, v_d2)`` of
    (21)-(24) at each time of ``t`` (sim time, s), from ``reference.sample(t)``."""
    from car_control.reference.flat_output import car_reference

    n = t.size
    out = {k: [0.0] * n for k in ("x", "y", "theta", "phi", "v1", "v2")}
    xs, ys, ths, phs, v1s, v2s = (out[k] for k in ("x", "y", "theta", "phi", "v1", "v2"))
    sample = reference.sample
    for i, ti in enumerate(t.tolist()):
        r = car_reference(sample(ti), wheelbase)
        xs[i] = r.x
        ys[i] = r.y
        ths[i] = r.theta
        phs[i] = r.phi
        v1s[i] = r.v1
        v2s[i] = r.v2
    arrays = {k: np.asarray(v, dtype=float) for k, v in out.items()}
    arrays["theta"] = np.unwrap(arrays["theta"])
    return arrays


def trailer_reference_states(reference: Any, t: np.ndarray, wheelbase: float,
                             trailers: Sequence[float]) -> dict[str, np.ndarray]:
    """For a car towing ``trailers`` whose last axle follows ``reference``: the last axle's reference
    ``(x_d, y_d, theta_d)`` (theta_d the last trailer's heading), the car's ``phi_d`` and feedforward
    ``(v_d1, v_d2)``, from the flatness reference of a car with trailers ((21)-(24) generalised,
    :func:`car_control.reference.trailer_flat.trailer_reference`) at each time of ``t`` (s)."""
    from car_control.reference.derivatives import output_derivatives
    from car_control.reference.trailer_flat import trailer_reference

    order = len(trailers) + 3
    rows = []
    for ti in t.tolist():
        xs, ys, direction = output_derivatives(reference, ti, order)
        r = trailer_reference(xs, ys, direction, wheelbase, trailers)
        rows.append((xs[0], ys[0], r.state[-1], r.state[3], r.v1, r.v2))
    table = np.asarray(rows, dtype=float).reshape(len(rows), 6)
    out = {k: table[:, i] for i, k in enumerate(("x", "y", "theta", "phi", "v1", "v2"))}
    out["theta"] = np.unwrap(out["theta"])
    return out


def tracking_errors(arrays: Mapping[str, np.ndarray], ref: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Errors reference minus actual (x~ = x_d - x), heading error wrapped, and the cartesian norm."""
    ex = ref["x"] - arrays["x"]
    ey = ref["y"] - arrays["y"]
    return {"x": ex, "y": ey, "theta": wrap_angle(ref["theta"] - arrays["theta"]),
            "phi": ref["phi"] - arrays["phi"], "cartesian": np.hypot(ex, ey),
            "v1": arrays["v1"] - ref["v1"], "v2": arrays["v2"] - ref["v2"]}


def _feedforward_deviation(t: np.ndarray, err: Mapping[str, np.ndarray], ref: Mapping[str, np.ndarray],
                           since: float | None) -> dict[str, Any] | None:
    if since is None:
        return None
    m = t >= since
    if not np.any(m):
        return None
    out: dict[str, Any] = {"since": float(since)}
    for k in ("v1", "v2"):
        d = err[k][m]
        scale = float(np.max(np.abs(ref[k][m])))
        out[f"max_abs_{k}_minus_feedforward"] = float(np.max(np.abs(d)))
        out[f"rms_{k}_minus_feedforward"] = rms(d)
        out[f"max_abs_feedforward_{k}"] = scale
        out[f"relative_{k}"] = float(np.max(np.abs(d)) / scale) if scale > 0 else None
    return out


def trajectory_metrics(arrays: Mapping[str, np.ndarray], ref: Mapping[str, np.ndarray],
                       converged_m: float = CONVERGED_M) -> dict[str, Any]:
    """Tracking metrics against the reference states of :func:`reference_states`."""
    t = arrays["t"]
    err = tracking_errors(arrays, ref)
    t_conv = settle_time(t, err["cartesian"] < converged_m)
    after = (t >= t_conv) if t_conv is not None else np.zeros(t.size, dtype=bool)
    metrics: dict[str, Any] = {
        "kind": ReferenceKind.TRAJECTORY.value,
        "converged_below_m": converged_m,
        "time_to_converge": t_conv,
        "peak_error": {k: peak(t, err[k]) for k in ("x", "y", "theta", "phi", "cartesian")},
        "transient_peak_error": {k: overshoot_peak(err[k]) for k in ("x", "y", "theta", "phi")},
        "initial_error": {k: float(err[k][0]) for k in ("x", "y", "theta", "phi", "cartesian")},
        "final_error": {k: float(err[k][-1]) for k in ("x", "y", "theta", "phi", "cartesian")},
        "rms_error": {k: rms(err[k]) for k in ("x", "y", "theta", "phi", "cartesian")},
        "rms_error_after_convergence": {k: rms(err[k][after]) for k in ("x", "y", "theta", "phi", "cartesian")}
        if np.any(after) else None,
        "inputs": input_summary(arrays),
        "feedforward": {"max_abs_v1": float(np.max(np.abs(ref["v1"]))), "max_abs_v2": float(np.max(np.abs(ref["v2"])))},
        "inputs_minus_feedforward_after_convergence": _feedforward_deviation(t, err, ref, t_conv),
        "inputs_minus_feedforward_1s_after_convergence":
            _feedforward_deviation(t, err, ref, None if t_conv is None else t_conv + 1.0),
    }
    return metrics


# -- point stabilisation --------------------------------------------------------------------------
def goal_errors(arrays: Mapping[str, np.ndarray], goal: Sequence[float]) -> dict[str, np.ndarray]:
    """Pose in the goal's frame (the goal is at the origin of it) and the steering angle."""
    gx, gy, gth = (float(v) for v in goal)
    c, s = math.cos(gth), math.sin(gth)
    dx, dy = arrays["x"] - gx, arrays["y"] - gy
    ex, ey = c * dx + s * dy, -s * dx + c * dy
    return {"x": ex, "y": ey, "theta": wrap_angle(arrays["theta"] - gth), "phi": arrays["phi"].copy(),
            "cartesian": np.hypot(ex, ey)}


def goal_metrics(arrays: Mapping[str, np.ndarray], goal: Sequence[float]) -> dict[str, Any]:
    """Point-stabilisation metrics: final errors, tolerance entry times, settle times, v1 sign changes."""
    t = arrays["t"]
    err = goal_errors(arrays, goal)
    ang = np.maximum(np.abs(err["theta"]), np.abs(err["phi"]))
    tolerances = []
    for pos_tol, ang_tol in GOAL_TOLERANCES:
        ok = (err["cartesian"] <= pos_tol) & (ang <= ang_tol)
        tolerances.append({"position_m": pos_tol, "angle_rad": ang_tol, "time_to_enter": settle_time(t, ok)})
    settle = {f"{band:g}": {k: settle_time(t, np.abs(err[k]) <= band) for k in ("x", "y", "theta", "phi")}
              for band in SETTLE_BANDS}
    v1 = arrays["v1"]
    v1_scale = float(np.max(np.abs(v1))) if v1.size else 0.0
    threshold = max(1e-12, 1e-9 * v1_scale)
    changes = sign_changes(t, v1, threshold)
    moving = np.nonzero(np.abs(v1) > 1e-3)[0]
    return {
        "kind": ReferenceKind.GOAL.value,
        "goal": [float(v) for v in goal],
        "initial_error": {k: float(err[k][0]) for k in ("x", "y", "theta", "phi", "cartesian")},
        "final_error": {k: float(err[k][-1]) for k in ("x", "y", "theta", "phi", "cartesian")},
        "peak_error": {k: peak(t, err[k]) for k in ("x", "y", "theta", "phi", "cartesian")},
        "tolerances": tolerances,
        "settle_times": settle,
        "v1_sign_changes": {"threshold": threshold, "count": len(changes), "intervals": changes,
                            "times": [0.5 * (a + b) for a, b in changes]},
        "last_time_moving": float(t[moving[-1]]) if moving.size else None,
        "inputs": input_summary(arrays),
    }


# -- path following ----------------------------------------------------------------------------
def path_errors(arrays: Mapping[str, np.ndarray], path: Any) -> dict[str, np.ndarray]:
    """Path coordinates of each row (Sect. 2.3): signed distance ``d`` (m) of the rear axle to ``path``
    (``path.project(x, y, hint_s)``, the previous ``s`` as hint) and heading relative to the path
    tangent ``theta_p = theta - theta_t`` (rad, wrapped). For a path with cusps (``path.segments``)
    the coordinates are those of the nearest segment."""
    segments = getattr(path, "segments", None)
    if segments is not None:
        per = [path_errors(arrays, seg) for seg in segments]
        d = np.vstack([p["d"] for p in per])
        nearest = np.argmin(np.abs(d), axis=0)
        cols = np.arange(d.shape[1])
        return {"d": d[nearest, cols], "theta_p": np.vstack([p["theta_p"] for p in per])[nearest, cols]}
    xs, ys = arrays["x"].tolist(), arrays["y"].tolist()
    d = [0.0] * len(xs)
    theta_t = [0.0] * len(xs)
    hint = None
    for i, (x, y) in enumerate(zip(xs, ys)):
        p = path.project(x, y, hint)
        hint = _field(p, "s", 0)
        d[i] = _field(p, "d", 1)
        theta_t[i] = _field(p, "theta_t", 2)
    return {"d": np.asarray(d, dtype=float), "theta_p": wrap_angle(arrays["theta"] - np.asarray(theta_t, dtype=float))}


def path_distances(arrays: Mapping[str, np.ndarray], path: Any) -> np.ndarray:
    """Signed distance (m) of each row's rear axle to ``path``; see :func:`path_errors`."""
    return path_errors(arrays, path)["d"]


def _field(projection: Any, name: str, index: int) -> float:
    if hasattr(projection, name):
        return float(getattr(projection, name))
    return float(projection[index])


def path_metrics(arrays: Mapping[str, np.ndarray], path: Any, converged_m: float = CONVERGED_M,
                 errors: Mapping[str, np.ndarray] | None = None) -> dict[str, Any]:
    """Path-following metrics: distance to the path and heading relative to its tangent."""
    t = arrays["t"]
    e = path_errors(arrays, path) if errors is None else errors
    d, theta_p = e["d"], e["theta_p"]
    return {
        "kind": ReferenceKind.PATH.value,
        "converged_below_m": converged_m,
        "time_to_converge": settle_time(t, np.abs(d) < converged_m),
        "initial_distance": float(d[0]),
        "final_distance": float(d[-1]),
        "peak_distance": peak(t, d),
        "rms_distance": rms(d),
        "final_heading_error": float(theta_p[-1]),
        "peak_heading_error": peak(t, theta_p),
        "inputs": input_summary(arrays),
    }


def path_xy(path: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """The points of a path reference (all segments of a path with cusps), for the figures."""
    segments = getattr(path, "segments", None)
    if segments is not None:
        parts = [p for p in (path_xy(seg) for seg in segments) if p is not None]
        if not parts:
            return None
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    for xs, ys in (("xs", "ys"), ("x", "y")):
        if hasattr(path, xs) and hasattr(path, ys):
            return np.asarray(getattr(path, xs), dtype=float), np.asarray(getattr(path, ys), dtype=float)
    return None


# -- the table: what each kind of reference gives ------------------------------------------------
def _goal_pose(reference: Any) -> tuple[float, float, float]:
    return (reference.x, reference.y, reference.theta) if hasattr(reference, "theta") else tuple(reference)


def _analyse_trajectory(arrays: Mapping[str, np.ndarray], reference: Any, wheelbase: float,
                        trailers: Sequence[float] = ()) -> tuple[dict[str, Any], dict[str, Any]]:
    ref = (trailer_reference_states(reference, arrays["t"], wheelbase, trailers) if trailers
           else reference_states(reference, arrays["t"], wheelbase))
    return trajectory_metrics(arrays, ref), {"ref_states": ref, "err": tracking_errors(arrays, ref)}


def _analyse_goal(arrays: Mapping[str, np.ndarray], reference: Any, wheelbase: float,
                  trailers: Sequence[float] = ()) -> tuple[dict[str, Any], dict[str, Any]]:
    goal = _goal_pose(reference)
    return goal_metrics(arrays, goal), {"goal": goal, "err": goal_errors(arrays, goal)}


def _analyse_path(arrays: Mapping[str, np.ndarray], reference: Any, wheelbase: float,
                  trailers: Sequence[float] = ()) -> tuple[dict[str, Any], dict[str, Any]]:
    e = path_errors(arrays, reference)
    return path_metrics(arrays, reference, errors=e), {"err": e, "path_xy": path_xy(reference)}


def _f(v: Any, unit: str = "") -> str:
    return "n/a" if v is None else f"{v:.3g}{unit}"


def _summary_trajectory(metrics: Mapping[str, Any]) -> str:
    fe = metrics["final_error"]
    return (f"converged (<{metrics['converged_below_m']:g} m) at {_f(metrics['time_to_converge'], ' s')}, "
            f"final error {_f(fe['cartesian'], ' m')} / theta {_f(fe['theta'], ' rad')}, "
            f"max |v1| {_f(metrics['inputs']['max_abs_v1']['value'], ' m/s')}")


def _summary_goal(metrics: Mapping[str, Any]) -> str:
    fe = metrics["final_error"]
    tol = metrics["tolerances"][0]
    return (f"final error {_f(fe['cartesian'], ' m')}, theta {_f(fe['theta'], ' rad')}, phi {_f(fe['phi'], ' rad')}; "
            f"within {tol['position_m']:g} m/{tol['angle_rad']:g} rad from {_f(tol['time_to_enter'], ' s')}; "
            f"v1 sign changes {metrics['v1_sign_changes']['count']}")


def _summary_path(metrics: Mapping[str, Any]) -> str:
    return (f"final distance {_f(metrics['final_distance'], ' m')}, "
            f"peak {_f(metrics['peak_distance']['value'], ' m')}, converged at {_f(metrics['time_to_converge'], ' s')}")


@dataclass(frozen=True)
class KindMetrics:
    """What the tools derive from a run with one kind of reference.

    ``analyse(arrays, reference, wheelbase, trailers)``: ``(metrics, figure inputs)``, the metrics carrying
    ``kind``, the figure inputs those :func:`car_tools.figures.write_figures` takes (``ref_states``,
    ``err``, ``goal``, ``path_xy``); ``summary(metrics)``: one line for the terminal.
    """

    analyse: Callable[[Mapping[str, np.ndarray], Any, float, Sequence[float]], tuple[dict[str, Any], dict[str, Any]]]
    summary: Callable[[Mapping[str, Any]], str]


#: The tools' part of the table of reference kinds: metrics.
KIND_METRICS: Mapping[ReferenceKind, KindMetrics] = MappingProxyType({
    ReferenceKind.TRAJECTORY: KindMetrics(_analyse_trajectory, _summary_trajectory),
    ReferenceKind.PATH: KindMetrics(_analyse_path, _summary_path),
    ReferenceKind.GOAL: KindMetrics(_analyse_goal, _summary_goal),
})


def analyse_run(arrays: Mapping[str, np.ndarray], kind: Any, reference: Any, wheelbase: float,
                steered_point: str = "rear_axle", trailers: Sequence[float] = ()
                ) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(metrics, figure inputs)`` of a run with a ``kind`` reference: the metrics JSON-friendly
    (with the run's duration and rows), the figure inputs with ``kind`` and ``wheelbase``. A path
    is measured at the strategy's ``steered_point`` (the front axle for Stanley: its rear axle runs
    inside a circle by design), named in the metrics. ``trailers`` (d_1..d_N, m): the arrays are
    the last axle's (:func:`car_tools.steered_point.at_last_axle`) and a trajectory's reference
    states are those of :func:`trailer_reference_states`."""
    kind = reference_kind(kind)
    t = arrays["t"]
    common = {"duration": float(t[-1] - t[0]) if t.size else 0.0, "rows": int(t.size)}
    if kind is ReferenceKind.PATH:
        common["steered_point"] = steered_point
        if steered_point != "rear_axle":
            x, y = steered_xy(arrays["x"], arrays["y"], arrays["theta"], wheelbase, steered_point)
            arrays = {**arrays, "x": x, "y": y}
    m, plot = KIND_METRICS[kind].analyse(arrays, reference, wheelbase, tuple(trailers))
    return json_safe({**common, **m}), {"kind": kind, "wheelbase": wheelbase, **plot}


def run_metrics(arrays: Mapping[str, np.ndarray], kind: Any, reference: Any, wheelbase: float) -> dict[str, Any]:
    """The metrics of a run with a ``kind`` reference (a :class:`ReferenceKind` or its name), JSON-friendly."""
    return analyse_run(arrays, kind, reference, wheelbase)[0]


def summary_line(metrics: Mapping[str, Any]) -> str:
    """One line for the terminal (the kind's ``summary``; "no metrics" without a kind)."""
    kind = metrics.get("kind")
    if kind not in KIND_NAMES:
        return "no metrics"
    return KIND_METRICS[ReferenceKind(kind)].summary(metrics)
