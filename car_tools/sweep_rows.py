"""The rows of ``car sweep``: one run, or a chunk of runs advanced together, to its ``runs.csv`` row.

A chunk (:func:`plan_chunks`) holds runs that can share a batch (:func:`car_tools.batch_run.group_key`);
:func:`evaluate_chunk` runs it through :func:`car_tools.batch_run.run_batch` and computes each row's
errors at the strategy's steered point (:mod:`car_tools.compare`, shared across the chunk by
:mod:`car_tools.sweep_metrics`) from the TRUE car state (the one the sensing noise does not touch);
:func:`evaluate` does the same for one run with the scalar loop. Both give the same row.
"""
from __future__ import annotations

import contextlib
import io
import math
from typing import Any, Mapping, Sequence

import numpy as np

from car_tools.sweep_spec import Run


def true_arrays(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The run's arrays with the TRUE car state as x, y, theta, phi (``true_*`` of
    :func:`car_tools.headless.simulate` with ``truth``), the commands as they were."""
    out = {k: np.asarray(v, dtype=float) for k, v in arrays.items() if not k.startswith("true_")}
    for k in ("x", "y", "theta", "phi"):
        if "true_" + k in arrays:
            out[k] = np.asarray(arrays["true_" + k], dtype=float)
    return out


def _row_from_arrays(run: Run, scenario: Any, arrays: Mapping[str, np.ndarray], guards: Mapping[str, Any],
                     loop_s: float, error: np.ndarray) -> dict[str, Any]:
    """The result columns of one finished run from its true-state ``arrays`` and ``error`` (m, at
    the steered point, :func:`car_tools.compare.error_signal`)."""
    from car_tools.compare import effort_summary, error_summary, saturation_summary

    row: dict[str, Any] = {}
    summary = error_summary(arrays["t"], error, run.success.after, run.success.threshold)
    row.update({k: summary.get(k) for k in ("time_to_converge", "final_error", "rms_after", "max_after")})
    row.update(effort_summary(arrays))
    sat = saturation_summary(arrays, scenario.vehicle.actuators, guards)
    row.update(saturated_fraction=sat["saturated_fraction"], guard_count=sat["guard_count"])
    row.update(final_x=arrays["x"][-1], final_y=arrays["y"][-1], final_theta=arrays["theta"][-1],
               final_phi=arrays["phi"][-1], steps=scenario.steps, loop_seconds=loop_s)
    value = row.get(run.success.metric)
    finite = all(np.all(np.isfinite(arrays[k])) for k in ("x", "y", "theta", "phi"))
    row["success"] = bool(finite and value is not None and math.isfinite(value) and value < run.success.threshold)
    row["status"] = "ok"
    return row


def _error_row(exc: BaseException) -> dict[str, Any]:
    return {"success": False, "status": "error: " + " ".join(f"{type(exc).__name__}: {exc}".split())[:200]}


def _references(scenarios: Sequence[Any]) -> list[Any]:
    """Each scenario's reference as the runs build it (:func:`car_tools.report.build_run_reference`),
    one object per distinct reference."""
    from car_tools.report import build_run_reference

    built: dict[tuple, Any] = {}
    out = []
    for sc in scenarios:
        key = (repr(sc.reference), sc.vehicle.wheelbase, sc.control_period, sc.duration)
        if key not in built:
            built[key] = build_run_reference(sc)
        out.append(built[key])
    return out


def _rows(chunk_runs: Sequence[Run], scenarios: Sequence[Any], arrays: Sequence[Mapping[str, np.ndarray]],
          guards: Sequence[Mapping[str, Any]], loop_s: Sequence[float]) -> list[dict[str, Any]]:
    """The result columns of finished runs (their errors computed together, :mod:`car_tools.sweep_metrics`)."""
    from car_tools.steered_point import steered_point_of
    from car_tools.sweep_metrics import run_errors

    truth = [true_arrays(a) for a in arrays]
    references = _references(scenarios)
    points = [steered_point_of(sc.strategy.name) for sc in scenarios]
    wheelbases = [sc.vehicle.wheelbase for sc in scenarios]
    errors: list[Any] = [None] * len(scenarios)
    by_kind: dict[str, list[int]] = {}
    for i, run in enumerate(chunk_runs):
        by_kind.setdefault(run.kind, []).append(i)
    for kind, idx in by_kind.items():
        got = run_errors(kind, [references[i] for i in idx], [truth[i] for i in idx],
                         [wheelbases[i] for i in idx], [points[i] for i in idx])
        for i, e in zip(idx, got):
            errors[i] = e
    return [_row_from_arrays(run, sc, a, g, s, e)
            for run, sc, a, g, s, e in zip(chunk_runs, scenarios, truth, guards, loop_s, errors)]


def evaluate(run: Run, scenario_file: str) -> dict[str, Any]:
    """Run one scenario with the scalar headless loop (:func:`car_tools.headless.simulate`) and
    return its row."""
    from car_tools.headless import simulate
    from car_tools.scenario import parse_scenario

    try:
        scenario = parse_scenario(dict(run.scenario))
        with contextlib.redirect_stderr(io.StringIO()):  # the loop's saturation notes: saturated_fraction
            arrays, guards, _, loop_s = simulate(scenario, truth=True)
        row = _rows([run], [scenario], [arrays], [guards], [loop_s])[0]
    except Exception as exc:  # noqa: BLE001 - one failed run is a row, not the end of the sweep
        row = _error_row(exc)
    return {"scenario_file": scenario_file, "runner": "scalar", **row}


def evaluate_chunk(chunk: Sequence[tuple[Run, str]]) -> list[dict[str, Any]]:
    """The rows of a chunk of runs (in its order), advanced together by the batch path
    (:func:`car_tools.batch_run.run_batch`, which runs what it cannot batch with the scalar loop).
    A run whose scenario does not parse is an error row; if the batch or the rows' metrics raise,
    each run is answered by :func:`evaluate`. ``loop_seconds`` of a batched run is its share of the
    batch's loop time."""
    from car_tools.batch_run import run_batch
    from car_tools.scenario import parse_scenario

    rows: list[dict[str, Any] | None] = [None] * len(chunk)
    parsed: list[tuple[int, Any]] = []
    for i, (run, path) in enumerate(chunk):
        try:
            parsed.append((i, parse_scenario(dict(run.scenario))))
        except Exception as exc:  # noqa: BLE001 - one failed run is a row
            rows[i] = {**_base_row(run), "scenario_file": path, "runner": "", **_error_row(exc)}
    runs = [chunk[i][0] for i, _ in parsed]
    scenarios = [sc for _, sc in parsed]
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            result = run_batch(scenarios, record=True)
        share = result.loop_seconds / max(1, len(parsed))
        done = _rows(runs, scenarios, result.arrays, result.guards, [share] * len(parsed))
    except Exception:  # noqa: BLE001 - the scalar loop answers each run by its own rules
        for i, _ in parsed:
            rows[i] = {**_base_row(chunk[i][0]), **evaluate(*chunk[i])}
        return [r for r in rows if r is not None]
    for j, (i, _) in enumerate(parsed):
        run, path = chunk[i]
        runner = "batch" if result.mode[j] == "batch" else result.mode[j]
        rows[i] = {**_base_row(run), "scenario_file": path, "runner": runner, **done[j]}
    return [r for r in rows if r is not None]


#: Runs per chunk of a group the batch path cannot take (its strategy has no batch law): small,
#: so that the workers share the scalar runs.
SCALAR_CHUNK = 8


def plan_chunks(items: Sequence[tuple[Run, str]], max_chunk: int = 64) -> list[list[tuple[Run, str]]]:
    """Items grouped by what decides a batch (strategy and gains, the controller's and the car's
    wheelbase, period, duration, RK4 substeps: :func:`car_tools.batch_run.group_key`, read from the
    runs' scenario mappings without parsing them again), split into chunks of at most ``max_chunk``
    runs (:data:`SCALAR_CHUNK` for a strategy without a batch law), the costliest (control periods x
    runs) first so that workers finish together. Grouping is only a plan: the batch runner groups a
    chunk's runs again by their parsed scenarios."""
    import json

    from car_control.strategies import strategy_class

    groups: dict[str, list[tuple[Run, str]]] = {}
    cost: dict[str, float] = {}
    size_of: dict[str, int] = {}
    for item in items:
        sc = item[0].scenario
        vehicle = sc.get("vehicle") or {}
        key = json.dumps([sc.get("strategy"), vehicle.get("wheelbase"), vehicle.get("substeps"),
                          sc.get("control_period"), sc.get("duration")], sort_keys=True, default=repr)
        if key not in size_of:
            try:
                law = getattr(strategy_class(item[0].strategy_name), "batch_command", None)
            except (ValueError, KeyError):
                law = None
            size_of[key] = max_chunk if callable(law) else min(max_chunk, SCALAR_CHUNK)
            try:
                cost[key] = float(sc.get("duration", 1.0)) / float(sc.get("control_period") or 0.001)
            except (TypeError, ValueError):
                cost[key] = 1.0
        groups.setdefault(key, []).append(item)
    chunks: list[tuple[float, list[tuple[Run, str]]]] = []
    for key, members in groups.items():
        parts = max(1, math.ceil(len(members) / size_of[key]))
        size = math.ceil(len(members) / parts)
        for k in range(0, len(members), size):
            part = members[k:k + size]
            chunks.append((cost[key] * len(part), part))
    chunks.sort(key=lambda c: -c[0])
    return [c for _, c in chunks]


def _base_row(run: Run) -> dict[str, Any]:
    row = {"run_id": run.run_id, "task": run.task, "strategy": run.strategy, "strategy_name": run.strategy_name,
           "kind": run.kind, "nonideality": run.nonideality, "level": run.level, "seed": run.seed,
           "success_metric": run.success.metric, "success_threshold": run.success.threshold}
    row.update(zip(("dx0", "dy0", "dtheta0", "dphi0"), run.start_offset))
    row.update(run.varied)
    return row
