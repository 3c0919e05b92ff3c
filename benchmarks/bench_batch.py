"""Benchmark the batch path: batch steps/s against the scalar headless loop on the same runs.

For each batch-capable law (:data:`SCENARIOS`: the law on one of its scenarios; ideal car, the
scenario's period) the runs start from states
drawn around the scenario's (seeded), ``--duration`` s each. For each N the batch
runner (:func:`car_tools.batch_run.run_batch`) advances all N runs in lockstep; the scalar
runner (:func:`car_tools.headless.simulate`) runs the first ``min(N, --scalar-runs)`` of the
same runs one by one (its rate does not depend on N: one run after the other). A step is one
control period of one run. The largest difference of the final states (batch vs scalar, on the
runs both did) is printed too.

    python benchmarks/bench_batch.py [--sizes 1 10 100 1000] [--duration 1.0] [--scalar-runs 10] [--exact]

``--sweep SPEC`` times the sweep's own runs instead (e.g. ``config/sweeps/benchmark.yaml``): its runs
grouped as ``car sweep`` batches them (:func:`car_tools.batch_run.group_key`), each group by the
batch runner and ``--scalar-runs`` of its runs by the scalar loop, then the whole sweep: batch
steps/s against the scalar loop's (its rate per group, weighted by the group's steps).
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import os
import sys
import time

import numpy as np

from car_tools.batch_run import EXACT_NUMPY_ENV, FINAL_KEYS, numpy_matches_libm, run_batch
from car_tools.headless import simulate
from car_tools.scenario import load_scenario

#: The batch-capable laws and the scenario each is timed on.
SCENARIOS = {"approximate_linearization": "fig05_approxlin_sinusoid",
             "dynamic_feedback_linearization": "fig12_dynfl_circle",
             "static_feedback_linearization": "fig05_approxlin_sinusoid",
             "input_scaling_path_following": "path_circle_input_scaling_path_following",
             "smooth_time_varying": "path_circle_smooth_time_varying",
             "nonsmooth_time_varying": "park_nonsmooth_time_varying",
             "input_scaling_path_parking": "park_reeds_shepp",
             "pure_pursuit": "path_circle_pure_pursuit",
             "stanley": "path_circle_stanley",
             "rear_wheel_feedback": "path_circle_rear_wheel_feedback",
             "lqr": "path_circle_lqr"}


def scenarios(n: int, duration: float, seed: int = 12, name: str = "fig05_approxlin_sinusoid",
              strategy: str | None = None) -> list:
    """``n`` copies of ``name`` (with ``strategy`` and its default gains if given) with start states
    spread around its own (x, y +-0.3 m, theta +-0.3 rad)."""
    base = load_scenario(name, [f"duration={duration!r}"])
    if strategy is not None and strategy != base.strategy.name:
        base = dataclasses.replace(base, strategy=dataclasses.replace(base.strategy, name=strategy, gains={}))
    rng = np.random.default_rng(seed)
    x0, y0, th0, ph0 = base.initial_state
    out = []
    for _ in range(n):
        dx, dy, dth = rng.uniform(-0.3, 0.3, 3)
        out.append(dataclasses.replace(base, initial_state=(x0 + float(dx), y0 + float(dy), th0 + float(dth), ph0)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 10, 100, 1000])
    ap.add_argument("--duration", type=float, default=1.0, help="sim s per run")
    ap.add_argument("--scalar-runs", type=int, default=10, help="most runs the scalar loop times per N")
    ap.add_argument("--strategies", nargs="+", default=list(SCENARIOS), choices=list(SCENARIOS))
    ap.add_argument("--exact", action="store_true",
                    help="re-run under EXACT_NUMPY_ENV (numpy's libm-exact trigonometry: batch == scalar bitwise)")
    ap.add_argument("--sweep", default=None, metavar="SPEC",
                    help="time the runs of this sweep file, grouped as car sweep batches them")
    ap.add_argument("--limit", type=int, default=None, help="with --sweep: its first N runs")
    args = ap.parse_args(argv)
    if args.exact and any(os.environ.get(k) != v for k, v in EXACT_NUMPY_ENV.items()):
        os.execve(sys.executable, [sys.executable, *sys.argv], dict(os.environ, **EXACT_NUMPY_ENV))
    print(f"numpy trigonometry equals libm (bitwise batch): {numpy_matches_libm()}")
    if args.sweep:
        return bench_sweep(args)
    for strategy in args.strategies:
        base = load_scenario(SCENARIOS[strategy])
        print(f"\n{strategy} ({SCENARIOS[strategy]}, {args.duration:g} s per run, "
              f"{base.control_period * 1e3:g} ms period)")
        bench(args, SCENARIOS[strategy], strategy)
    return 0


def bench(args: argparse.Namespace, name: str, strategy: str | None = None) -> None:
    """One table: N, scalar and batch steps/s, speed-up, largest final difference."""
    worst_all = 0.0
    print(f"{'N':>6} {'scalar steps/s':>15} {'batch steps/s':>14} {'speed-up':>9} {'max |diff|':>11}")
    for n in args.sizes:
        runs = scenarios(n, args.duration, name=name, strategy=strategy)
        result = run_batch(runs)
        batch_rate = result.steps / result.loop_seconds
        m = min(n, args.scalar_runs)
        worst = 0.0
        steps = 0
        t0 = time.perf_counter()
        with contextlib.redirect_stderr(io.StringIO()):   # the policy's saturation warnings
            for i in range(m):
                arrays, _g, _d, _s = simulate(runs[i])
                steps += runs[i].steps
                worst = max(worst, max(abs(float(arrays[k][-1]) - float(result.final[k][i])) for k in FINAL_KEYS))
        scalar_rate = steps / (time.perf_counter() - t0)
        worst_all = max(worst_all, worst)
        print(f"{n:>6} {scalar_rate:>15,.0f} {batch_rate:>14,.0f} {batch_rate / scalar_rate:>8.1f}x {worst:>11.1e}")
        sys.stdout.flush()
    if worst_all > 1e-9:
        print("(max |diff| > 1e-9: runs started near the chained singularity theta = pi/2 amplify the last-bit\n"
              " differences of numpy's AVX-512 tan/arctan from libm; --exact removes them, see EXACT_NUMPY_ENV)")


def bench_sweep(args: argparse.Namespace) -> int:
    """Per batch group of the sweep: runs, steps, batch and scalar steps/s; then the whole sweep."""
    from car_tools.batch_run import group_key
    from car_tools.scenario import parse_scenario
    from car_tools.sweep_spec import load_sweep

    sweep = load_sweep(args.sweep)
    runs = sweep.runs if args.limit is None else sweep.runs[:args.limit]
    groups: dict[tuple, list] = {}
    names: dict[tuple, str] = {}
    for run in runs:
        sc = parse_scenario(dict(run.scenario))
        key = group_key(sc)
        groups.setdefault(key, []).append(sc)
        names.setdefault(key, f"{run.task}/{run.strategy}")
    print(f"{args.sweep}: {len(runs)} runs in {len(groups)} batch groups")
    print(f"{'group':<28} {'runs':>5} {'steps':>10} {'batch steps/s':>14} {'scalar steps/s':>15} {'speed-up':>9} mode")
    batch_s = scalar_s = 0.0
    for key, scs in groups.items():
        with contextlib.redirect_stderr(io.StringIO()):
            result = run_batch(scs)
            t0 = time.perf_counter()
            m = min(len(scs), args.scalar_runs)
            for sc in scs[:m]:
                simulate(sc)
            scalar_rate = sum(sc.steps for sc in scs[:m]) / (time.perf_counter() - t0)
        rate = result.steps / result.loop_seconds
        batch_s += result.loop_seconds
        scalar_s += result.steps / scalar_rate
        modes = sorted(set(result.mode))
        print(f"{names[key]:<28} {len(scs):>5} {result.steps:>10,} {rate:>14,.0f} {scalar_rate:>15,.0f} "
              f"{rate / scalar_rate:>8.1f}x {', '.join(modes)}")
        sys.stdout.flush()
    total = sum(sc.steps for scs in groups.values() for sc in scs)
    print(f"{'whole sweep':<28} {len(runs):>5} {total:>10,} {total / batch_s:>14,.0f} {total / scalar_s:>15,.0f} "
          f"{scalar_s / batch_s:>8.1f}x  (closed loops only: batch {batch_s:.1f} s, scalar {scalar_s:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
