"""The one writer of a run's outputs, and the analysis behind them (pure: no bag reading, no ROS).

:func:`write_run_outputs` is shared by the headless runner, the ROS runner and ``car report``
(:mod:`car_tools.report_cmd`, which also reads bags): ``trajectory.csv`` (t, x, y, theta, phi, v1, v2
at full float precision, then the reference and error columns of :mod:`car_tools.trajectory_columns`),
``scenario.yaml`` (the resolved scenario), ``metrics.json`` and the PNG figures.
:func:`analyse` turns a run's arrays into its metrics and figure inputs.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from car_control.reference.kinds import ReferenceKind, reference_kind

COLUMNS = ("t", "x", "y", "theta", "phi", "v1", "v2")
TRAJECTORY_CSV = "trajectory.csv"
SCENARIO_YAML = "scenario.yaml"
METRICS_JSON = "metrics.json"


# -- trajectory.csv ------------------------------------------------------------------------------
def write_trajectory_csv(path: Path, arrays: Mapping[str, Any],
                         columns: Mapping[str, Any] | None = None) -> Path:
    """``arrays`` as CSV with the columns :data:`COLUMNS`, then the ``columns`` given (the reference
    and error columns of :mod:`car_tools.trajectory_columns`, same length), every float as its
    shortest exact repr, LF line ends. The :data:`COLUMNS` part of a line does not depend on
    ``columns``: a reader of the first seven columns sees the same bytes with or without them."""
    names = list(COLUMNS) + [str(c) for c in (columns or {})]
    if len(set(names)) != len(names):
        raise ValueError(f"trajectory.csv: duplicate column in {','.join(names)}")
    data = [np.asarray(arrays[c], dtype=float) for c in COLUMNS]
    data += [np.asarray(v, dtype=float) for v in (columns or {}).values()]
    sizes = {v.size for v in data}
    if len(sizes) != 1:
        raise ValueError(f"trajectory.csv: columns of different lengths {sorted(sizes)}")
    # One repr per float over the row-major flat list (C-level map), then rows of len(names) cells.
    cells = list(map(repr, np.column_stack(data).ravel().tolist())) if data[0].size else []
    lines = [",".join(names)]
    lines.extend(map(",".join, zip(*[iter(cells)] * len(names))))
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return Path(path)


def read_trajectory_csv(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a ``trajectory.csv``: the :data:`COLUMNS` (required, first and in order) and any
    reference or error columns after them (files written before those existed have none)."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
        if tuple(header[:len(COLUMNS)]) != COLUMNS or len(set(header)) != len(header):
            raise ValueError(f"{path}: columns must start with {','.join(COLUMNS)} (each once), "
                             f"got {','.join(header)}")
        data = np.loadtxt(fh, delimiter=",", ndmin=2)
    if data.size == 0:
        raise ValueError(f"{path}: no rows")
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {len(header)} columns in the header, {data.shape[1]} in the rows")
    return {c: data[:, i].copy() for i, c in enumerate(header)}


# -- scenario.yaml -------------------------------------------------------------------------------
def scenario_data(scenario: Any) -> dict[str, Any]:
    """The resolved scenario as a mapping that :func:`car_tools.scenario.parse_scenario` re-reads."""
    data = dict(scenario.raw) if getattr(scenario, "raw", None) else {}
    data["name"] = scenario.name
    if "initial_state" not in data and "initial_chained" not in data:
        data["initial_state"] = list(scenario.initial_state)
    return data


def write_scenario_yaml(path: Path, scenario: Any) -> Path:
    text = "# resolved scenario of this run (overrides applied)\n" + yaml.safe_dump(
        scenario_data(scenario), sort_keys=False, default_flow_style=None)
    Path(path).write_text(text, encoding="utf-8")
    return Path(path)


def load_run_scenario(path: Path) -> Any:
    from car_tools.scenario import parse_scenario, read_scenario_file

    return parse_scenario(read_scenario_file(path), default_name=Path(path).parent.name)


# -- the one writer -------------------------------------------------------------------------------
def _finite_arrays(arrays: Mapping[str, Any]) -> dict[str, np.ndarray]:
    from car_tools.trajectory_columns import trailer_columns

    out = {c: np.asarray(arrays[c], dtype=float) for c in COLUMNS}
    out.update({c: np.unwrap(np.asarray(v, dtype=float)) for c, v in trailer_columns(arrays).items()})
    n = {c: v.size for c, v in out.items()}
    if len(set(n.values())) != 1 or out["t"].size == 0:
        raise ValueError(f"trajectory arrays must be non-empty and of equal length, got {n}")
    out["theta"] = np.unwrap(out["theta"])
    return out


def build_run_reference(scenario: Any) -> Any:
    """The reference of ``scenario``, exactly as the runs build it (trajectory sampled every control period)."""
    from car_control.reference.kinds import build_reference_from_spec

    return build_reference_from_spec(scenario.reference, scenario.vehicle.wheelbase,
                                     scenario.control_period, scenario.duration)


def analyse(arrays: Mapping[str, np.ndarray], scenario: Any, reference: Any
            ) -> tuple[dict[str, Any], dict[str, Any]]:
    """(metrics, figure inputs) of a run; ``scenario`` may be None (inputs only)."""
    from car_tools import metrics as M
    from car_tools.steered_point import LAST_TRAILER_AXLE, at_last_axle, steered_point_of
    from car_tools.trajectory_columns import trailer_metrics

    t = arrays["t"]
    if scenario is None:
        m = M.json_safe({"duration": float(t[-1] - t[0]), "rows": int(t.size), "kind": None,
                         "inputs": M.input_summary(arrays)})
        return m, {"kind": None}
    point = steered_point_of(scenario.strategy.name)
    trailers = tuple(getattr(scenario.vehicle, "trailers", ()))
    measured = arrays
    if point == LAST_TRAILER_AXLE:   # every error at the last axle: its pose replaces the car's
        measured = at_last_axle(arrays, trailers)
    if reference_kind(scenario.reference.kind) is ReferenceKind.PATH:
        metrics, plot = _analyse_path(measured, reference, scenario.vehicle.wheelbase,
                                      "rear_axle" if point == LAST_TRAILER_AXLE else point)
    else:
        metrics, plot = M.analyse_run(measured, scenario.reference.kind, reference, scenario.vehicle.wheelbase,
                                      steered_point="rear_axle" if point == LAST_TRAILER_AXLE else point,
                                      trailers=trailers if point == LAST_TRAILER_AXLE else ())
    if point == LAST_TRAILER_AXLE:
        metrics["steered_point"] = point
    if trailers:
        metrics["trailers"] = M.json_safe(trailer_metrics(arrays, trailers))
        plot["trailers"] = trailers
    return metrics, plot


def _analyse_path(arrays: Mapping[str, np.ndarray], path: Any, wheelbase: float, point: str
                  ) -> tuple[dict[str, Any], dict[str, Any]]:
    """:func:`car_tools.metrics.analyse_run` of a path run, with one projection pass that also keeps
    the arc length ``s`` of each row (the figure inputs gain ``s``, for trajectory.csv)."""
    from car_tools import metrics as M
    from car_tools.steered_point import steered_xy
    from car_tools.trajectory_columns import path_coordinates

    t = arrays["t"]
    common = {"duration": float(t[-1] - t[0]) if t.size else 0.0, "rows": int(t.size), "steered_point": point}
    if point != "rear_axle":
        x, y = steered_xy(arrays["x"], arrays["y"], arrays["theta"], wheelbase, point)
        arrays = {**arrays, "x": x, "y": y}
    coords = path_coordinates(arrays, path)
    err = {"d": coords["d"], "theta_p": coords["theta_p"]}
    metrics = M.path_metrics(arrays, path, errors=err)
    return M.json_safe({**common, **metrics}), {"kind": ReferenceKind.PATH, "wheelbase": wheelbase, "err": err,
                                                "path_xy": M.path_xy(path), "s": coords["s"]}


def write_run_outputs(out_dir: Path, arrays: Mapping[str, Any], scenario: Any, reference: Any = None, *,
                      figures: bool = True, extra: Mapping[str, Any] | None = None,
                      write_csv: bool = True, keep: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Write ``trajectory.csv``, ``scenario.yaml``, ``metrics.json`` and (``figures``) the PNGs of a
    run into ``out_dir``; returns the metrics. ``reference`` defaults to the scenario's, built as
    the runs build it; ``extra`` (JSON-friendly) is stored under ``metrics["run"]``. Entries of
    ``keep`` (an earlier metrics.json) that this call does not compute are kept as they were, and
    its ``files`` that still exist stay listed."""
    from car_tools.metrics import json_safe

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    arrays = _finite_arrays(arrays)
    if scenario is not None and reference is None:
        reference = build_run_reference(scenario)
    metrics, plot = analyse(arrays, scenario, reference)
    if extra:
        metrics["run"] = json_safe(dict(extra))
    if write_csv:
        from car_tools.trajectory_columns import extra_columns, trailer_columns
        write_trajectory_csv(out_dir / TRAJECTORY_CSV, arrays, {**trailer_columns(arrays), **extra_columns(plot)})
    if scenario is not None:
        write_scenario_yaml(out_dir / SCENARIO_YAML, scenario)
    files = []
    if figures:
        files = _figures(out_dir, arrays, scenario, plot)
    written = [TRAJECTORY_CSV] * write_csv + [SCENARIO_YAML] * (scenario is not None) + [METRICS_JSON]
    kept_files = [f for f in (keep or {}).get("files", []) if isinstance(f, str) and (out_dir / f).is_file()]
    for key, value in (keep or {}).items():
        metrics.setdefault(key, value)
    metrics["files"] = sorted(set(written + [p.name for p in files] + kept_files))
    (out_dir / METRICS_JSON).write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return metrics


def _figures(out_dir: Path, arrays: Mapping[str, np.ndarray], scenario: Any, plot: Mapping[str, Any]) -> list[Path]:
    from car_tools import figures as F

    if scenario is None:
        wheelbase = 1.0
        return [F.plot_motion(out_dir / "motion.png", arrays, wheelbase, "cartesian motion"),
                F.plot_inputs(out_dir / "inputs.png", arrays, None, "inputs")]
    return F.write_figures(out_dir, arrays, plot["kind"], plot["wheelbase"], scenario.name,
                           ref_states=plot.get("ref_states"), err=plot.get("err"), goal=plot.get("goal"),
                           path_xy=plot.get("path_xy"), trailers=plot.get("trailers", ()))
