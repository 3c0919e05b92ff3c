"""``car compare RUN_DIR...``: one table and overlaid figures for several runs (pure: no ROS).

Each run folder is one written by ``car run`` (headless or ROS, :mod:`car_tools.report`):
``trajectory.csv`` and ``scenario.yaml`` are needed, ``metrics.json`` (guard counts under
``run.guards``) and ``diagnostics.csv`` are read when present.

The error of a run is taken at the point its strategy steers (:attr:`Strategy.steered_point`): the
rear axle ``(x, y)``, the front axle ``(x + l cos theta, y + l sin theta)`` (eq. (4) geometry) or
the last trailer's axle (the reference then is that axle's, :func:`car_tools.steered_point.at_last_axle`),
against the scenario's reference built as the runs build it
(:func:`car_tools.report.build_run_reference`):

- path: the distance ``|d|`` of the steered point to the path (``SampledPath.project``, Sect. 2.3;
  for a path with cusps the nearest segment), m;
- goal: the distance of the steered point to the goal's steered point, m (the final pose error
  ``(x, y, theta, phi)`` in the goal's frame is reported beside it);
- trajectory: the distance of the steered point to the same point of the reference car (21)-(24), m.

Per run the table gives (definitions, all from the rows ``k`` of ``trajectory.csv``):

- ``rms_after`` / ``max_after``: RMS and largest error over ``t >= t_end - after`` (default the
  last 10 s), m;
- ``time_to_converge``: the first time from which the error stays below ``threshold`` (default
  2 cm) to the end of the run, s (None if it is above it at the end);
- control effort: ``rms_v1`` (m/s), ``rms_v2`` (rad/s) over the whole run, and
  ``effort_v2 = sum_k v2_k^2 (t_{k+1} - t_k)``, the integral of v2^2 under the zero-order hold the
  simulator applies, rad^2/s;
- ``saturated_fraction``: the fraction of commands that reach a bound, the input guard's
  (``car_common.bounds.DEFAULT_BOUNDS``: |v1| = max_speed or |v2| = max_steering_rate, where the
  guard clips) or the vehicle's (``|v1| > speed_limit``, ``|v2| > steering_rate_limit``, or
  ``|phi|`` at ``steering_angle_limit`` with v2 pushing it further), and ``guard_count``, the
  strategy's singularity guards of ``metrics.json``.
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from car_tools.report import METRICS_JSON, SCENARIO_YAML, TRAJECTORY_CSV
from car_tools.steered_point import LAST_TRAILER_AXLE, at_last_axle, steered_point_of, steered_xy

#: Default length of the final window the "after the transient" errors are taken over, s.
DEFAULT_AFTER_S = 10.0
#: Default error below which a run counts as converged, m.
DEFAULT_THRESHOLD_M = 0.02
#: Relative tolerance for a command counted as at a bound.
BOUND_RTOL = 1e-9
#: Steering angle within this of its limit counts as at the limit, rad.
ANGLE_AT_LIMIT_RAD = 1e-6


@dataclass
class RunComparison:
    """What :func:`compare_run` derives from one run folder."""

    label: str
    folder: str
    strategy: str
    profile: str
    steered_point: str
    kind: str
    metrics: dict[str, Any]
    t: np.ndarray = field(repr=False)
    error: np.ndarray = field(repr=False)
    xy: tuple[np.ndarray, np.ndarray] = field(repr=False)
    reference_xy: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)


def error_signal(arrays: Mapping[str, np.ndarray], kind: str, reference: Any, wheelbase: float, point: str
                 ) -> tuple[np.ndarray, dict[str, Any]]:
    """The error (m, >= 0) of each row at the steered point, and the kind's extra entries
    (the final pose error for a goal)."""
    from car_tools import metrics as M

    sx, sy = steered_xy(arrays["x"], arrays["y"], arrays["theta"], wheelbase, point)
    if kind == "path":
        shifted = {**arrays, "x": sx, "y": sy}
        return np.abs(M.path_errors(shifted, reference)["d"]), {}
    if kind == "goal":
        gx, gy, gth = M._goal_pose(reference)
        gsx, gsy = steered_xy(np.asarray([gx]), np.asarray([gy]), np.asarray([gth]), wheelbase, point)
        err = M.goal_errors(arrays, (gx, gy, gth))
        final = {k: float(err[k][-1]) for k in ("x", "y", "theta", "phi", "cartesian")}
        return np.hypot(sx - gsx[0], sy - gsy[0]), {"final_pose_error": final}
    if kind == "trajectory":
        ref = M.reference_states(reference, arrays["t"], wheelbase)
        rx, ry = steered_xy(ref["x"], ref["y"], ref["theta"], wheelbase, point)
        return np.hypot(sx - rx, sy - ry), {}
    raise ValueError(f"reference kind {kind!r} cannot be compared")


# -- the numbers ----------------------------------------------------------------------------------
def error_summary(t: np.ndarray, error: np.ndarray, after: float, threshold: float) -> dict[str, Any]:
    """RMS and max of ``error`` over ``t >= t_end - after`` and the time from which it stays below
    ``threshold`` (:func:`car_tools.metrics.settle_time`)."""
    from car_tools.metrics import rms, settle_time

    finite = np.isfinite(error)
    window = (t >= t[-1] - after) & finite
    return {
        "after_s": float(after), "window_start": float(t[-1] - after) if t.size else None,
        "rms_after": rms(error[window]) if np.any(window) else None,
        "max_after": float(np.max(error[window])) if np.any(window) else None,
        "threshold_m": float(threshold),
        "time_to_converge": settle_time(t, finite & (error < threshold)),
        "final_error": float(error[-1]),
        "min_error": float(np.min(error[finite])) if np.any(finite) else None,
        "time_of_min": float(t[finite][int(np.argmin(error[finite]))]) if np.any(finite) else None,
    }


def effort_summary(arrays: Mapping[str, np.ndarray]) -> dict[str, float]:
    """RMS of v1 (m/s) and v2 (rad/s), and the integral of v2^2 under the zero-order hold
    (``sum_k v2_k^2 (t_{k+1} - t_k)``, rad^2/s)."""
    from car_tools.metrics import rms

    t, v2 = arrays["t"], arrays["v2"]
    dt = np.diff(t)
    return {"rms_v1": rms(arrays["v1"]), "rms_v2": rms(v2),
            "effort_v2": float(np.sum(np.square(v2[:-1]) * dt)) if t.size > 1 else 0.0}


def _at_bound(values: np.ndarray, bound: float) -> np.ndarray:
    if not math.isfinite(bound):
        return np.zeros(values.shape, dtype=bool)
    return np.abs(values) >= bound * (1.0 - BOUND_RTOL)


def saturation_summary(arrays: Mapping[str, np.ndarray], actuators: Any, guards: Mapping[str, Any] | None
                       ) -> dict[str, Any]:
    """Fraction of commands at a bound (input guard or vehicle limit, see the module docstring)
    and the strategy's guard counts."""
    from car_common.bounds import DEFAULT_BOUNDS

    v1, v2, phi = arrays["v1"], arrays["v2"], arrays["phi"]
    angle_limit = float(getattr(actuators, "steering_angle_limit", math.inf))
    parts = {
        "input_guard": _at_bound(v1, DEFAULT_BOUNDS.max_speed) | _at_bound(v2, DEFAULT_BOUNDS.max_steering_rate),
        "speed_limit": np.abs(v1) > float(getattr(actuators, "speed_limit", math.inf)),
        "steering_rate_limit": np.abs(v2) > float(getattr(actuators, "steering_rate_limit", math.inf)),
        "steering_angle_limit": (np.abs(phi) >= angle_limit - ANGLE_AT_LIMIT_RAD) & (v2 * phi > 0.0)
        if math.isfinite(angle_limit) else np.zeros(v1.shape, dtype=bool),
    }
    anyone = np.zeros(v1.shape, dtype=bool)
    for mask in parts.values():
        anyone |= mask
    n = max(1, v1.size)
    counts = {}
    for name, g in (guards or {}).items():
        c = g.get("count", 0) if isinstance(g, Mapping) else g
        counts[str(name)] = int(c) if isinstance(c, (int, float)) and math.isfinite(c) else 0
    return {"saturated_fraction": float(np.count_nonzero(anyone)) / n,
            "by_bound": {k: float(np.count_nonzero(m)) / n for k, m in parts.items()},
            "guards": counts, "guard_count": int(sum(counts.values()))}


# -- one run folder -------------------------------------------------------------------------------
def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _diagnostics_rows(path: Path) -> int | None:
    if not path.is_file():
        return None
    try:
        with open(path, encoding="utf-8") as fh:
            return max(0, sum(1 for line in fh if line.strip()) - 1)
    except OSError:
        return None


def compare_run(folder: Path, after: float = DEFAULT_AFTER_S, threshold: float = DEFAULT_THRESHOLD_M
                ) -> RunComparison:
    """The comparison entries of one run folder; ValueError (one line) if it is not a run."""
    from car_tools import metrics as M
    from car_tools.report import build_run_reference, load_run_scenario, read_trajectory_csv

    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder}: not a folder")
    missing = [n for n in (TRAJECTORY_CSV, SCENARIO_YAML) if not (folder / n).is_file()]
    if missing:
        raise ValueError(f"{folder}: not a run folder (no {' and no '.join(missing)}; "
                         f"'car run SCENARIO --out {folder}' writes them)")
    try:
        arrays = read_trajectory_csv(folder / TRAJECTORY_CSV)
        scenario = load_run_scenario(folder / SCENARIO_YAML)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{folder}: {' '.join(str(exc).split())}") from None
    arrays = {k: np.asarray(v, dtype=float) for k, v in arrays.items()}
    if not all(np.all(np.isfinite(v)) for v in arrays.values()):
        raise ValueError(f"{folder}: {TRAJECTORY_CSV} holds non-finite values")
    arrays["theta"] = np.unwrap(arrays["theta"])
    wheelbase = scenario.vehicle.wheelbase
    strategy = scenario.strategy.name
    point = steered_point_of(strategy)
    if point == LAST_TRAILER_AXLE:   # the last trailer's axle: its pose replaces the car's in every error
        arrays = at_last_axle(arrays, scenario.vehicle.trailers)
    kind = str(getattr(scenario.reference.kind, "value", scenario.reference.kind))
    reference = build_run_reference(scenario)
    error, extra = error_signal(arrays, kind, reference, wheelbase, point)
    saved = _read_json(folder / METRICS_JSON)
    run = saved.get("run") if isinstance(saved.get("run"), dict) else {}
    raw_vehicle = scenario.raw.get("vehicle") if isinstance(scenario.raw, Mapping) else None
    profile = raw_vehicle.get("profile", "ideal") if isinstance(raw_vehicle, Mapping) else "ideal"
    metrics = {
        "scenario": scenario.name, "strategy": strategy, "profile": str(profile), "steered_point": point,
        "kind": kind, "duration": float(arrays["t"][-1] - arrays["t"][0]), "rows": int(arrays["t"].size),
        **error_summary(arrays["t"], error, after, threshold), **extra,
        **effort_summary(arrays),
        **saturation_summary(arrays, scenario.vehicle.actuators, run.get("guards")),
        "diagnostics_rows": _diagnostics_rows(folder / "diagnostics.csv"),
        "runner": run.get("runner", run.get("transport")),
    }
    ref_xy = None
    if kind == "path":
        ref_xy = M.path_xy(reference)
    elif kind == "trajectory":
        ref = M.reference_states(reference, arrays["t"], wheelbase)
        ref_xy = steered_xy(ref["x"], ref["y"], ref["theta"], wheelbase, point)
    elif kind == "goal":
        gx, gy, gth = M._goal_pose(reference)
        ref_xy = steered_xy(np.asarray([gx]), np.asarray([gy]), np.asarray([gth]), wheelbase, point)
    return RunComparison(scenario.name, str(folder), strategy, str(profile), point, kind, M.json_safe(metrics),
                         arrays["t"], error, steered_xy(arrays["x"], arrays["y"], arrays["theta"], wheelbase, point),
                         ref_xy)


# -- the table and figures ------------------------------------------------------------------------
COLUMNS_MD = (
    ("run", "label", "s"), ("strategy", "strategy", "s"), ("profile", "profile", "s"),
    ("point", "steered_point", "s"), ("RMS after (m)", "rms_after", "e"), ("max after (m)", "max_after", "e"),
    ("converged (s)", "time_to_converge", "f"), ("final (m)", "final_error", "e"), ("RMS v1 (m/s)", "rms_v1", "g"),
    ("RMS v2 (rad/s)", "rms_v2", "g"), ("int v2^2 (rad^2/s)", "effort_v2", "g"),
    ("saturated", "saturated_fraction", "%"), ("guards", "guard_count", "d"),
)


def _cell(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    if fmt == "s":
        return str(value)
    if fmt == "e":
        return f"{value:.3e}"
    if fmt == "f":
        return f"{value:.2f}"
    if fmt == "%":
        return f"{100.0 * value:.1f}%"
    if fmt == "d":
        return str(int(value))
    return f"{value:.3g}"


def markdown_table(runs: Sequence[RunComparison]) -> str:
    """The comparison table (markdown), and for goal runs a second one with the final pose error."""
    after = {r.metrics.get("after_s") for r in runs}
    thr = {r.metrics.get("threshold_m") for r in runs}
    lines = [f"Error at the steered point; 'after' = the last {', '.join(f'{a:g}' for a in after)} s; "
             f"converged = stays below {', '.join(f'{x:g}' for x in thr)} m to the end.", "",
             "| " + " | ".join(c[0] for c in COLUMNS_MD) + " |", "|" + "---|" * len(COLUMNS_MD)]
    for r in runs:
        row = {**r.metrics, "label": r.label}
        lines.append("| " + " | ".join(_cell(row.get(key), fmt) for _, key, fmt in COLUMNS_MD) + " |")
    goals = [r for r in runs if "final_pose_error" in r.metrics]
    if goals:
        lines += ["", "Final pose error of the goal runs (goal frame):", "",
                  "| run | x (m) | y (m) | theta (rad) | phi (rad) | distance (m) | closest (m) | at t (s) |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in goals:
            fe = r.metrics["final_pose_error"]
            cells = [_cell(fe.get(k), "e") for k in ("x", "y", "theta", "phi", "cartesian")]
            cells += [_cell(r.metrics.get("min_error"), "e"), _cell(r.metrics.get("time_of_min"), "f")]
            lines.append(f"| {r.label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_figures(out_dir: Path, runs: Sequence[RunComparison]) -> list[Path]:
    """``compare_paths.png`` (steered points of all runs with the references, x-y) and
    ``compare_errors.png`` (error vs time, log scale)."""
    import matplotlib

    from car_tools.figures import DPI, decimate

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    out_dir = Path(out_dir)
    fig = Figure(figsize=(7.0, 6.0), dpi=DPI)
    ax = fig.subplots()
    drawn: set[tuple] = set()
    for r in runs:
        if r.reference_xy is not None:
            rx, ry = (np.asarray(a, dtype=float) for a in r.reference_xy)
            key = (rx.size, float(rx[0]), float(ry[0]), float(rx[-1]), float(ry[-1]))
            if key not in drawn:
                drawn.add(key)
                if rx.size == 1:
                    ax.plot(rx, ry, "k*", markersize=12, label="goal" if len(drawn) == 1 else None)
                else:
                    idx = decimate(rx.size, rx, ry)
                    ax.plot(rx[idx], ry[idx], "k--", lw=1.0, label="reference" if len(drawn) == 1 else None)
        x, y = r.xy
        idx = decimate(x.size, x, y)
        ax.plot(x[idx], y[idx], lw=1.2, label=f"{r.label} ({r.steered_point})")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("steered points of the runs")
    paths = out_dir / "compare_paths.png"
    fig.savefig(paths)
    fig = Figure(figsize=(7.0, 4.5), dpi=DPI)
    ax = fig.subplots()
    for r in runs:
        idx = decimate(r.t.size, r.error)
        ax.semilogy(r.t[idx], np.maximum(r.error[idx], 1e-9), lw=1.0, label=r.label)
    for thr in sorted({r.metrics.get("threshold_m") for r in runs if r.metrics.get("threshold_m")}):
        ax.axhline(thr, color="k", ls=":", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("error at the steered point (m)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    errors = out_dir / "compare_errors.png"
    fig.savefig(errors)
    return [paths, errors]


def compare_runs(folders: Sequence[Path], after: float = DEFAULT_AFTER_S, threshold: float = DEFAULT_THRESHOLD_M,
                 progress: bool = False) -> list[RunComparison]:
    """:func:`compare_run` of each folder (labels made unique)."""
    if not math.isfinite(after) or after <= 0:
        raise ValueError(f"--after must be a finite number of seconds > 0, got {after!r}")
    if not math.isfinite(threshold) or threshold <= 0:
        raise ValueError(f"--threshold must be a finite distance > 0 m, got {threshold!r}")
    runs = []
    seen: dict[str, int] = {}
    for folder in folders:
        if progress:
            print(f"car compare: reading {folder}", file=sys.stderr, flush=True)
        r = compare_run(Path(folder), after, threshold)
        n = seen.get(r.label, 0)
        seen[r.label] = n + 1
        if n:
            r.label = f"{r.label} ({Path(folder).name})" if Path(folder).name != r.label else f"{r.label} #{n + 1}"
        runs.append(r)
    return runs


def write_outputs(out_dir: Path, runs: Sequence[RunComparison], figures: bool = True) -> list[Path]:
    """``compare.md``, ``compare.json`` and (``figures``) the PNGs in ``out_dir``."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"--out {out_dir} is a file, not a folder")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        md = out_dir / "compare.md"
        md.write_text("# Comparison of runs\n\n" + markdown_table(runs), encoding="utf-8")
        js = out_dir / "compare.json"
        js.write_text(json.dumps({"runs": [{"label": r.label, "folder": r.folder, **r.metrics} for r in runs]},
                                 indent=2, allow_nan=False) + "\n", encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"--out {out_dir}: cannot write: {exc.strerror or exc}") from None
    return [md, js] + (write_figures(out_dir, runs) if figures else [])


# -- the subcommand -------------------------------------------------------------------------------
def add_arguments(parser: Any) -> None:
    parser.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run folders written by 'car run'")
    parser.add_argument("--out", type=Path, default=None,
                        help="also write compare.md, compare.json and the figures into this folder")
    parser.add_argument("--after", type=float, default=DEFAULT_AFTER_S,
                        help=f"RMS/max error over the last SECONDS of each run (default {DEFAULT_AFTER_S:g})")
    parser.add_argument("--threshold", type=float, default=DEFAULT_THRESHOLD_M,
                        help=f"converged once the error stays below this, m (default {DEFAULT_THRESHOLD_M:g})")
    parser.add_argument("--no-figures", action="store_true", help="with --out: no PNG figures")


def run(args: Any) -> int:
    runs = compare_runs(args.runs, args.after, args.threshold, progress=True)
    sys.stdout.write(markdown_table(runs))
    if args.out is not None:
        for p in write_outputs(args.out, runs, figures=not args.no_figures):
            print(f"car compare: wrote {p}", file=sys.stderr)
    return 0
