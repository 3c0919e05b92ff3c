"""``car paper --out DIR``: run the chapter's eight simulations headless and write a reproduction report.

Each scenario ``config/scenarios/<name>.yaml`` of :data:`PAPER_SCENARIOS` runs headless into
``DIR/<name>/`` (trajectory.csv, metrics.json, scenario.yaml, figures), in parallel worker processes.
``DIR/report.md`` and ``DIR/report.json`` then set what the chapter states about each simulation
beside what the run measured, with PASS/FAIL for every checkable statement. The exit code is
non-zero only when a run fails (crashes); failed statements are reported, not fatal.

This module runs the scenarios; the statements are checked in :mod:`car_tools.paper_statements` and the
report is written by :mod:`car_tools.paper_report`.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
import traceback
from dataclasses import asdict
from pathlib import Path
from typing import Any, Sequence

from car_tools.paper_report import write_report
from car_tools.paper_statements import check_statements

#: The chapter's simulations (Figs. 5-47), in figure order.
PAPER_SCENARIOS: tuple[str, ...] = (
    "fig05_approxlin_sinusoid",
    "fig09_dynfl_chained_sinusoid",
    "fig12_dynfl_circle",
    "fig16_dynfl_eight",
    "fig20_smooth_tv_eta2",
    "fig27_smooth_tv_eta4",
    "fig34_nonsmooth_tv_I",
    "fig41_nonsmooth_tv_II",
)


# -- running ------------------------------------------------------------------------------------
def _run_one(job: tuple[str, str, Sequence[str], bool]) -> dict[str, Any]:
    """Worker: run one scenario headless into its folder; never raises (errors are returned)."""
    name, out_root, overrides, figures = job
    start = time.perf_counter()
    try:
        from car_tools.headless import run_headless
        from car_tools.scenario import load_scenario

        scenario = load_scenario(name, overrides)
        result = run_headless(scenario, Path(out_root) / name, figures=figures)
        return {"name": name, "ok": True, "seconds": time.perf_counter() - start,
                "loop_seconds": result.loop_seconds, "steps": result.steps, "metrics": result.metrics,
                "strategy": scenario.strategy.name, "gains": dict(scenario.strategy.gains),
                "duration": scenario.duration, "description": scenario.description,
                "initial_state": list(scenario.initial_state), "wheelbase": scenario.vehicle.wheelbase}
    except Exception as exc:  # noqa: BLE001 - one failing scenario must not stop the others
        return {"name": name, "ok": False, "seconds": time.perf_counter() - start,
                "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}


def _expected_cost(name: str, overrides: Sequence[str]) -> float:
    try:
        from car_tools.scenario import load_scenario

        return float(load_scenario(name, overrides).steps)
    except Exception:  # noqa: BLE001 - a broken scenario fails later, in its worker, with its message
        return 0.0


#: Modules the forkserver imports once for all workers.
PRELOAD_MODULES = ["car_tools.paper", "car_tools.headless", "car_tools.report", "car_tools.figures",
                   "matplotlib.backends.backend_agg", "car_control.strategies.approximate_linearization",
                   "car_control.strategies.dynamic_feedback_linearization",
                   "car_control.strategies.smooth_time_varying", "car_control.strategies.nonsmooth_time_varying"]


def _preload() -> None:
    """Import what every worker needs once, before forking."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401

    import car_tools.figures  # noqa: F401
    import car_tools.headless  # noqa: F401
    import car_tools.report  # noqa: F401
    from car_control.strategies import strategy_class, strategy_names

    for name in strategy_names():
        try:
            strategy_class(name)
        except Exception:  # noqa: BLE001 - reported by the run that uses it
            pass


def run_paper(out_dir: Path, names: Sequence[str] = PAPER_SCENARIOS, jobs: int = 2,
              overrides: Sequence[str] = (), figures: bool = True, log=print) -> dict[str, Any]:
    """Run ``names`` into ``out_dir``; returns the report (also written as report.md / report.json)."""
    from car_tools.scenario import scenario_names

    start = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    known = set(scenario_names())
    missing = [n for n in names if n not in known]
    for n in missing:
        log(f"car paper: skipping {n}: no config/scenarios/{n}.yaml")
    todo = [n for n in names if n in known]
    _preload()
    todo.sort(key=lambda n: -_expected_cost(n, overrides))  # longest first: better load balance
    jobs_list = [(n, str(out_dir), list(overrides), figures) for n in todo]
    results: dict[str, dict[str, Any]] = {}
    jobs = max(1, min(jobs, len(jobs_list) or 1))

    def done(res: dict[str, Any]) -> None:
        results[res["name"]] = res
        count = f"[{len(results)}/{len(jobs_list)}]"
        if res["ok"]:
            from car_tools.metrics import summary_line

            log(f"{count} {res['name']}: {res['seconds']:.2f} s (loop {res['loop_seconds']:.2f} s, "
                f"{res['steps']} steps): {summary_line(res['metrics'])}")
        else:
            log(f"{count} {res['name']}: FAILED after {res['seconds']:.2f} s: {res['error']}")

    if jobs == 1 or len(jobs_list) <= 1:
        for job in jobs_list:
            done(_run_one(job))
    else:
        # forkserver, not fork: the caller may hold threads (DDS, in a ROS process or a test run)
        # whose locks a plain fork would copy held. The server imports the modules once and
        # forks each worker from that clean, single-threaded process.
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD_MODULES)
        with ctx.Pool(jobs) as pool:
            for res in pool.imap_unordered(_run_one, jobs_list, chunksize=1):
                done(res)
    ordered = {n: results[n] for n in names if n in results}
    statements = check_statements(ordered)
    wall = time.perf_counter() - start
    report = {"wall_seconds": wall, "jobs": jobs, "overrides": list(overrides), "missing": missing,
              "runs": {n: {k: v for k, v in r.items() if k != "metrics"} for n, r in ordered.items()},
              "statements": [asdict(s) for s in statements]}
    write_report(out_dir, report, ordered, statements)
    report["wall_seconds"] = time.perf_counter() - start
    return report


# -- CLI ----------------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("runs/paper"), help="output folder (default runs/paper)")
    parser.add_argument("--jobs", "-j", type=int, default=min(2, os.cpu_count() or 1),
                        help="worker processes (default 2)")
    parser.add_argument("--scenarios", nargs="+", default=list(PAPER_SCENARIOS), metavar="NAME",
                        help="run only these (default: all eight)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario entry in every run, e.g. --set duration=2")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def run(args: argparse.Namespace) -> int:
    if args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    report = run_paper(args.out, args.scenarios, args.jobs, args.overrides, not args.no_figures)
    failed = [n for n, r in report["runs"].items() if not r["ok"]]
    counts = {k: sum(s["result"] == k for s in report["statements"]) for k in ("PASS", "FAIL", "SKIP")}
    print(f"car paper: {len(report['runs'])} run(s), {len(failed)} failed; statements {counts['PASS']} PASS, "
          f"{counts['FAIL']} FAIL, {counts['SKIP']} SKIP; report {Path(args.out) / 'report.md'}")
    print(f"car paper: total wall time {report['wall_seconds']:.2f} s")
    if failed:
        print(f"car paper: failed runs: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
