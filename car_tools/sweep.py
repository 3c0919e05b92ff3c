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
import os
import sys
import time
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np

from car_tools.sweep_rows import evaluate_chunk, plan_chunks
from car_tools.sweep_spec import Run, Sweep, load_sweep, scenario_yaml
from car_tools.sweep_summary import write_summary

RUNS_CSV = "runs.csv"
BASE_COLUMNS = ("run_id", "task", "strategy", "strategy_name", "kind", "nonideality", "level", "seed",
                "dx0", "dy0", "dtheta0", "dphi0")
RESULT_COLUMNS = ("status", "success", "success_metric", "success_threshold", "time_to_converge",
                  "final_error", "rms_after", "max_after", "rms_v1", "rms_v2", "effort_v2",
                  "saturated_fraction", "guard_count", "final_x", "final_y", "final_theta", "final_phi",
                  "steps", "loop_seconds", "runner", "scenario_file")


def columns(sweep: Sweep) -> list[str]:
    return [*BASE_COLUMNS, *sweep.varied_keys, *RESULT_COLUMNS]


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
              executor: str = "local", address: str | None = None, max_chunk: int = 64
              ) -> tuple[int, int, float]:
    """Write the scenarios, run the unfinished ones (the first ``limit`` of the sweep), append rows.
    Returns (runs done now, runs skipped as finished, wall seconds)."""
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
    chunks = plan_chunks(todo, max_chunk)
    start = time.perf_counter()
    new = not csv_path.is_file()
    with open(csv_path, "a", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        if new:
            writer.writeheader()
            fh.flush()
        bar = _bar(len(todo), progress)
        try:
            for rows in map_chunks(chunks, workers, executor, address):
                for row in rows:
                    writer.writerow({k: _cell(row.get(k)) for k in cols})
                fh.flush()
                bar.update(len(rows))
        finally:
            bar.close()
    sort_rows(csv_path, [r.run_id for r in sweep.runs], cols)
    return len(todo), len(runs) - len(todo), time.perf_counter() - start


def map_chunks(chunks: Sequence[Sequence[tuple[Run, str]]], workers: int, executor: str = "local",
               address: str | None = None) -> Iterator[list[dict[str, Any]]]:
    """:func:`evaluate_chunk` over ``chunks``, yielding each chunk's rows as it finishes.

    ``local``: ``workers`` spawned processes of this machine. ``ray``: Ray tasks
    (:mod:`car_tools.sweep_ray`; a local Ray, or the cluster at ``address``). Every worker starts
    with :data:`car_tools.batch_run.EXACT_NUMPY_ENV`, so a batched run equals its scalar run bit for
    bit whatever the executor or the number of workers.
    """
    if not chunks:
        return
    from car_tools.batch_run import EXACT_NUMPY_ENV

    if executor == "ray":
        from car_tools.sweep_ray import map_chunks as ray_map_chunks

        rows = ray_map_chunks(evaluate_chunk, list(chunks), address, None if address else workers,
                              runtime_env={"env_vars": dict(EXACT_NUMPY_ENV)},
                              log=lambda line: print(line, file=sys.stderr))
        with contextlib.closing(rows):
            yield from rows
        return
    if executor != "local":
        raise ValueError(f"executor must be local or ray, got {executor!r}")
    import multiprocessing

    saved = {k: os.environ.get(k) for k in EXACT_NUMPY_ENV}
    os.environ.update(EXACT_NUMPY_ENV)   # inherited by the spawned workers (numpy reads it at import)
    try:
        pool = multiprocessing.get_context("spawn").Pool(max(1, min(workers, len(chunks))))
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    try:
        yield from pool.imap_unordered(evaluate_chunk, chunks)
    finally:
        pool.terminate()
        pool.join()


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


# -- the subcommand -------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", help="sweep file (YAML, see car_tools/sweep_spec.py), "
                                     "e.g. config/sweeps/benchmark.yaml")
    parser.add_argument("--out", type=Path, required=True, help="output folder (runs.csv, scenarios/, summary.md)")
    parser.add_argument("--limit", type=int, default=None, help="run only the first N runs of the sweep")
    parser.add_argument("--workers", type=int, default=2,
                        help="worker processes (default 2); with --executor ray, the CPUs of a local Ray")
    parser.add_argument("--executor", choices=("local", "ray"), default="local",
                        help="local: worker processes on this machine (default); ray: Ray tasks, on a local "
                             "Ray or the cluster at --address (needs pip install '.[ray]')")
    parser.add_argument("--address", default=None,
                        help="with --executor ray: the cluster's address (e.g. ray://head:10001 or auto); "
                             "default: start a local Ray")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    if args.limit is not None and args.limit < 1:
        raise ValueError(f"--limit must be >= 1, got {args.limit}")
    if not 1 <= args.workers <= 256:
        raise ValueError(f"--workers must be in [1, 256], got {args.workers}")
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file, not a folder")
    sweep = load_sweep(args.spec)
    n = len(sweep.runs) if args.limit is None else min(args.limit, len(sweep.runs))
    print(f"car sweep: {len(sweep.runs)} runs in {args.spec}, {n} selected, all scenarios checked", file=sys.stderr)
    if args.address is not None and args.executor != "ray":
        raise ValueError("--address is for --executor ray")
    done, skipped, wall = run_sweep(sweep, args.out, args.limit, args.workers, progress=not args.no_progress,
                                    executor=args.executor, address=args.address)
    rows = read_rows(args.out / RUNS_CSV)
    paths = write_summary(args.out, rows, sweep, wall)
    failed = sum(1 for r in rows if r.get("status") != "ok")
    rate = done / wall if wall > 0 and done else 0.0
    batched = sum(1 for r in rows if r.get("runner") == "batch")
    print(f"car sweep: {done} runs in {wall:.1f} s ({rate:.2f} runs/s, {args.workers} workers, {args.executor}), "
          f"{batched} of {len(rows)} rows by the batch path, "
          f"{skipped} already done, {failed} failed; wrote {', '.join(str(p) for p in paths)}")
    return 0
