"""``car sweep SPEC --out DIR [--limit N] [--workers N]``: a Monte Carlo of headless runs, one table.

The sweep file and its expansion: :mod:`car_tools.sweep_spec`. Each run's full scenario is written
to ``DIR/scenarios/<run_id>.yaml`` (``car run DIR/scenarios/<run_id>.yaml --headless`` reproduces
it exactly), run in-process by the headless loop (:func:`car_tools.headless.simulate`) in
``--workers`` processes, and one row per finished run is appended to ``DIR/runs.csv`` (sorted in the
sweep's order at the end; ``loop_seconds`` is the one wall-time column). The errors are
:mod:`car_tools.compare`'s (at the strategy's steered point; RMS / max over the success window
``after``; time to converge below the success threshold). A second call skips the run ids already in
``runs.csv`` (resume). Then ``DIR/summary.md`` (per task: strategies x conditions, success rate,
median and worst error, the winner of each condition), ``DIR/success_<task>.png`` (success heat map)
and ``DIR/errors_<task>.png`` (error distribution per strategy).
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import io
import math
import sys
import time
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from car_tools.sweep_spec import IDEAL, Run, Sweep, load_sweep, scenario_yaml

RUNS_CSV = "runs.csv"
SUMMARY_MD = "summary.md"
BASE_COLUMNS = ("run_id", "task", "strategy", "strategy_name", "kind", "nonideality", "level", "seed",
                "dx0", "dy0", "dtheta0", "dphi0")
RESULT_COLUMNS = ("status", "success", "success_metric", "success_threshold", "time_to_converge",
                  "final_error", "rms_after", "max_after", "rms_v1", "rms_v2", "effort_v2",
                  "saturated_fraction", "guard_count", "final_x", "final_y", "final_theta", "final_phi",
                  "steps", "loop_seconds", "scenario_file")


def columns(sweep: Sweep) -> list[str]:
    return [*BASE_COLUMNS, *sweep.varied_keys, *RESULT_COLUMNS]


def evaluate(run: Run, scenario_file: str) -> dict[str, Any]:
    """Run one scenario headless and return its row (errors of :mod:`car_tools.compare`)."""
    from car_tools.compare import effort_summary, error_signal, error_summary, saturation_summary, steered_point_of
    from car_tools.headless import simulate
    from car_tools.report import build_run_reference
    from car_tools.scenario import parse_scenario

    row: dict[str, Any] = {"scenario_file": scenario_file, "success": False}
    try:
        scenario = parse_scenario(dict(run.scenario))
        reference = build_run_reference(scenario)
        with contextlib.redirect_stderr(io.StringIO()):  # the loop's saturation notes: saturated_fraction
            arrays, guards, _, loop_s = simulate(scenario)
        arrays = {k: np.asarray(v, dtype=float) for k, v in arrays.items()}
        error, _ = error_signal(arrays, run.kind, reference, scenario.vehicle.wheelbase,
                                steered_point_of(scenario.strategy.name))
        summary = error_summary(arrays["t"], error, run.success.after, run.success.threshold)
        row.update({k: summary.get(k) for k in ("time_to_converge", "final_error", "rms_after", "max_after")})
        row.update(effort_summary(arrays))
        sat = saturation_summary(arrays, scenario.vehicle.actuators, guards)
        row.update(saturated_fraction=sat["saturated_fraction"], guard_count=sat["guard_count"])
        row.update(final_x=arrays["x"][-1], final_y=arrays["y"][-1], final_theta=arrays["theta"][-1],
                   final_phi=arrays["phi"][-1], steps=scenario.steps, loop_seconds=loop_s)
        value = row.get(run.success.metric)
        finite = all(np.all(np.isfinite(arrays[k])) for k in ("x", "y", "theta", "phi"))
        row["success"] = bool(finite and value is not None and math.isfinite(value)
                              and value < run.success.threshold)
        row["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - one failed run is a row, not the end of the sweep
        row["status"] = "error: " + " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
    return row


def _base_row(run: Run) -> dict[str, Any]:
    row = {"run_id": run.run_id, "task": run.task, "strategy": run.strategy, "strategy_name": run.strategy_name,
           "kind": run.kind, "nonideality": run.nonideality, "level": run.level, "seed": run.seed,
           "success_metric": run.success.metric, "success_threshold": run.success.threshold}
    row.update(zip(("dx0", "dy0", "dtheta0", "dphi0"), run.start_offset))
    row.update(run.varied)
    return row


def _work(item: tuple[Run, str]) -> dict[str, Any]:
    run, path = item
    return {**_base_row(run), **evaluate(run, path)}


def _work_chunk(chunk: Sequence[tuple[Run, str]]) -> list[dict[str, Any]]:
    """The rows of a chunk of runs, in the chunk's order: one Ray task of ``--executor ray``."""
    return [_work(item) for item in chunk]


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "1" if v else "0"
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def finished_ids(path: Path) -> set[str]:
    if not path.is_file():
        return set()
    with open(path, newline="", encoding="utf-8") as fh:
        return {r["run_id"] for r in csv.DictReader(fh) if r.get("run_id")}


def read_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def run_sweep(sweep: Sweep, out: Path, limit: int | None = None, workers: int = 2, progress: bool = True,
              executor: str = "local", address: str | None = None) -> tuple[int, int, float]:
    """Write the scenarios, run the unfinished ones (the first ``limit`` of the sweep), append rows.
    ``executor="ray"``: Ray tasks over chunks of runs (:func:`_ray_rows`). Returns (runs done now,
    runs skipped as finished, wall seconds)."""
    out = Path(out)
    (out / "scenarios").mkdir(parents=True, exist_ok=True)
    runs = sweep.runs if limit is None else sweep.runs[:limit]
    csv_path = out / RUNS_CSV
    cols = columns(sweep)
    if csv_path.is_file():
        with open(csv_path, newline="", encoding="utf-8") as fh:
            header = next(csv.reader(fh), [])
        if header != cols:
            raise ValueError(f"{csv_path}: its columns are not this sweep's; use another --out")
    done = finished_ids(csv_path)
    todo = []
    for run in runs:
        path = out / "scenarios" / f"{run.run_id}.yaml"
        if not path.is_file():
            path.write_text(scenario_yaml(run), encoding="utf-8")
        if run.run_id not in done:
            todo.append((run, str(Path("scenarios") / path.name)))
    start = time.perf_counter()
    new = not csv_path.is_file()
    with open(csv_path, "a", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        if new:
            writer.writeheader()
            fh.flush()
        bar = _bar(len(todo), progress)
        if executor == "ray" and todo:
            results, pool = _ray_rows(todo, workers, address), None
        elif workers <= 1 or len(todo) <= 1:
            results = map(_work, todo)
            pool = None
        else:
            import multiprocessing

            pool = multiprocessing.get_context("spawn").Pool(workers)
            results = pool.imap_unordered(_work, todo)
        try:
            for row in results:
                writer.writerow({k: _cell(row.get(k)) for k in cols})
                fh.flush()
                bar.update(1)
        finally:
            bar.close()
            if hasattr(results, "close"):
                results.close()  # --executor ray: cancel the tasks left, stop the Ray it started
            if pool is not None:
                pool.terminate()
                pool.join()
    sort_rows(csv_path, [r.run_id for r in sweep.runs], cols)
    return len(todo), len(runs) - len(todo), time.perf_counter() - start


# -- --executor ray (car_tools/sweep_ray.py; Ray imported only there) --------------------------------
#: At most this many runs in one Ray task (fewer for a short sweep: about 4 chunks per worker).
RAY_CHUNK_RUNS = 16


def _ray_rows(todo: Sequence[tuple[Run, str]], workers: int, address: str | None) -> Iterator[dict[str, Any]]:
    """The rows of ``todo`` as Ray tasks over chunks of runs, as the chunks finish: a local Ray of
    ``workers`` CPUs, or the cluster at ``address`` (chunk size from ``workers`` there too)."""
    from car_tools.sweep_ray import map_chunks

    size = max(1, min(RAY_CHUNK_RUNS, math.ceil(len(todo) / (4 * workers))))
    chunks = [list(todo[i:i + size]) for i in range(0, len(todo), size)]
    rows = map_chunks(_work_chunk, chunks, address, None if address else workers,
                      log=lambda line: print(line, file=sys.stderr))
    with contextlib.closing(rows):
        for chunk_rows in rows:
            yield from chunk_rows


def sort_rows(path: Path, order: Sequence[str], cols: Sequence[str]) -> None:
    """Rewrite ``runs.csv`` in the sweep's run order (workers finish in any order), atomically."""
    rank = {rid: i for i, rid in enumerate(order)}
    rows = read_rows(path)
    rows.sort(key=lambda r: rank.get(r.get("run_id", ""), len(rank)))
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(cols), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)


def _bar(total: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, disable=not enabled, unit="run", file=sys.stderr, dynamic_ncols=True,
                bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining} left, {rate_fmt}]")


# -- summary ----------------------------------------------------------------------------------------
def _float(v: str) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def summarise(rows: Sequence[Mapping[str, str]]) -> dict[str, dict[tuple[str, str], dict[str, float]]]:
    """task -> (strategy, condition) -> {n, success_rate, median, worst} (error = the success metric)."""
    cells: dict[str, dict[tuple[str, str], list[tuple[bool, float]]]] = {}
    for r in rows:
        cond = IDEAL if r["nonideality"] == IDEAL else f"{r['nonideality']}={r['level']}"
        err = _float(r.get(r.get("success_metric", ""), ""))
        cells.setdefault(r["task"], {}).setdefault((r["strategy"], cond), []).append(
            (r.get("success") == "1", err if math.isfinite(err) else math.inf))
    out: dict[str, dict[tuple[str, str], dict[str, float]]] = {}
    for task, by in cells.items():
        out[task] = {}
        for key, vals in by.items():
            errs = np.asarray([e for _, e in vals])
            out[task][key] = {"n": len(vals), "success_rate": sum(s for s, _ in vals) / len(vals),
                              "median": float(np.median(errs)), "worst": float(np.max(errs))}
    return out


def _order(items: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(items))


def write_summary(out: Path, rows: Sequence[Mapping[str, str]], sweep: Sweep, wall_s: float | None = None
                  ) -> list[Path]:
    """``summary.md`` and ``success_<task>.png`` from the rows."""
    out = Path(out)
    table = summarise(rows)
    strat_order = _order([r.strategy for r in sweep.runs])
    cond_order = _order([r.condition for r in sweep.runs])
    metric = {r.task: (r.success.metric, r.success.threshold) for r in sweep.runs}
    lines = ["# car sweep summary", "", " ".join(sweep.description.split()), "",
             f"{len(rows)} of {len(sweep.runs)} runs finished"
             + (f" (this call: {wall_s:.1f} s wall)" if wall_s is not None else "") + ".", "",
             "Cell: success rate, median / worst error (m) of the task's success metric at the strategy's "
             "steered point. Winner: highest success rate, then lowest median error.", ""]
    paths = []
    for task in _order([r.task for r in sweep.runs]):
        cells = table.get(task, {})
        if not cells:
            continue
        m, thr = metric[task]
        strats = [s for s in strat_order if any(k[0] == s for k in cells)]
        conds = [c for c in cond_order if any(k[1] == c for k in cells)]
        lines += [f"## {task} (success: {m} < {thr:g} m)", "",
                  "| strategy | " + " | ".join(conds) + " |", "|---|" + "---|" * len(conds)]
        for s in strats:
            lines.append(f"| {s} | " + " | ".join(
                f"{100 * cells[(s, c)]['success_rate']:.0f}%, {cells[(s, c)]['median']:.3g} / "
                f"{cells[(s, c)]['worst']:.3g}" if (s, c) in cells else "" for c in conds) + " |")
        winners = []
        for c in conds:
            cand = [(-cells[(s, c)]["success_rate"], cells[(s, c)]["median"], s) for s in strats if (s, c) in cells]
            winners.append(min(cand)[2] if cand else "")
        lines += ["| **winner** | " + " | ".join(winners) + " |", ""]
        paths.append(_heat_map(out / f"success_{task}.png", task, strats, conds, cells))
        errors = {st: [_float(r.get(m, "")) for r in rows if r["task"] == task and r["strategy"] == st]
                  for st in strats}
        paths.append(_error_plot(out / f"errors_{task}.png", task, m, thr, errors))
    md = out / SUMMARY_MD
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [md, *paths]


def _heat_map(path: Path, task: str, strats: list[str], conds: list[str],
              cells: Mapping[tuple[str, str], Mapping[str, float]]) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    grid = np.full((len(strats), len(conds)), np.nan)
    for i, s in enumerate(strats):
        for j, c in enumerate(conds):
            if (s, c) in cells:
                grid[i, j] = cells[(s, c)]["success_rate"]
    fig = Figure(figsize=(max(5.0, 1.2 + 0.9 * len(conds)), 1.6 + 0.45 * len(strats)), dpi=100)
    ax = fig.subplots()
    im = ax.imshow(grid, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto")
    ax.set_xticks(range(len(conds)), conds, rotation=45, ha="right", fontsize=7)
    ax.set_yticks(range(len(strats)), strats, fontsize=7)
    for i in range(len(strats)):
        for j in range(len(conds)):
            if np.isfinite(grid[i, j]):
                ax.text(j, i, f"{100 * grid[i, j]:.0f}", ha="center", va="center", fontsize=7)
    fig.colorbar(im, ax=ax, label="success rate")
    ax.set_title(f"{task}: success rate")
    fig.tight_layout()
    fig.savefig(path)
    return path


def _error_plot(path: Path, task: str, metric: str, threshold: float, errors: Mapping[str, list[float]]) -> Path:
    """The distribution of the success metric per strategy (all conditions and seeds; a failed or
    non-finite run is drawn at the top), log scale, with the success threshold."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    names = list(errors)
    finite = [e for v in errors.values() for e in v if math.isfinite(e) and e > 0]
    top = max(finite) * 2 if finite else 1.0
    data = [np.clip([e if math.isfinite(e) else top for e in errors[s]] or [top], 1e-12, top) for s in names]
    fig = Figure(figsize=(max(5.0, 1.5 + 0.8 * len(names)), 4.0), dpi=100)
    ax = fig.subplots()
    ax.boxplot(data, whis=(0, 100))
    ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=7)
    ax.set_yscale("log")
    ax.axhline(threshold, color="k", ls=":", lw=0.8, label=f"success threshold {threshold:g} m")
    ax.set_ylabel(f"{metric} (m)")
    ax.set_title(f"{task}: {metric} over all conditions and seeds")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return path


# -- the subcommand -------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", help="sweep file (YAML, see car_tools/sweep_spec.py), "
                                     "e.g. config/sweeps/benchmark.yaml")
    parser.add_argument("--out", type=Path, required=True, help="output folder (runs.csv, scenarios/, summary.md)")
    parser.add_argument("--limit", type=int, default=None, help="run only the first N runs of the sweep")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--executor", choices=("local", "ray"), default="local",
                        help="local (default): --workers processes here; ray: Ray tasks over chunks of runs "
                             "(pip install '.[ray]'), on a local Ray of --workers CPUs or the cluster at --address")
    parser.add_argument("--address", default=None,
                        help="with --executor ray: the Ray cluster (HOST:6379, auto, ray://HOST:10001); "
                             "default: start a local Ray and stop it at the end")


def run(args: argparse.Namespace) -> int:
    if args.limit is not None and args.limit < 1:
        raise ValueError(f"--limit must be >= 1, got {args.limit}")
    if not 1 <= args.workers <= 256:
        raise ValueError(f"--workers must be in [1, 256], got {args.workers}")
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file, not a folder")
    if args.address is not None and args.executor != "ray":
        raise ValueError("--address is for --executor ray")
    sweep = load_sweep(args.spec)
    n = len(sweep.runs) if args.limit is None else min(args.limit, len(sweep.runs))
    print(f"car sweep: {len(sweep.runs)} runs in {args.spec}, {n} selected, all scenarios checked", file=sys.stderr)
    done, skipped, wall = run_sweep(sweep, args.out, args.limit, args.workers, progress=not args.no_progress,
                                    executor=args.executor, address=args.address)
    rows = read_rows(args.out / RUNS_CSV)
    paths = write_summary(args.out, rows, sweep, wall)
    failed = sum(1 for r in rows if r.get("status") != "ok")
    rate = done / wall if wall > 0 and done else 0.0
    print(f"car sweep: {done} runs in {wall:.1f} s ({rate:.2f} runs/s, {args.workers} workers, {args.executor}), "
          f"{skipped} already done, {failed} failed; wrote {', '.join(str(p) for p in paths)}")
    return 0
