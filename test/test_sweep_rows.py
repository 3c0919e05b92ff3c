"""car_tools/sweep_rows.py: a chunk of runs by the batch path gives the rows of the scalar loop."""
from __future__ import annotations

import copy

import pytest

from car_tools.sweep_rows import evaluate, evaluate_chunk, plan_chunks
from car_tools.sweep_spec import expand

BATCH_SPEC = {
    "description": "batchable laws for the batch == scalar row test",
    "set": {"duration": 1.0},
    "tasks": [
        {"name": "sinusoid", "scenario": "fig05_approxlin_sinusoid",
         "success": {"metric": "rms_after", "threshold": 0.05, "after": 0.5},
         "strategies": [{"name": "approxlin", "strategy": "approximate_linearization"}]},
        {"name": "path", "success": {"metric": "rms_after", "threshold": 0.6, "after": 0.5},
         "strategies": [{"name": "rwf", "scenario": "path_circle_rear_wheel_feedback"}]},
    ],
    "nonidealities": {"rate": {"slow": {"vehicle.actuators.steering_rate_limit": 1.0}},
                      "delay": {"a": {"vehicle.actuators.command_delay": 0.02}}},
    "seeds": {"count": 3, "perturbation": {"x": 0.1, "y": 0.1, "theta": 0.1}},
}
NUMERIC = ("time_to_converge", "final_error", "rms_after", "max_after", "rms_v1", "rms_v2", "effort_v2",
           "saturated_fraction", "guard_count", "final_x", "final_y", "final_theta", "final_phi", "steps")


def batch_vs_scalar_rows(spec, max_chunk: int = 5) -> dict:
    """Every run of ``spec`` by evaluate_chunk (the batch path) and by evaluate (the scalar loop):
    the chunk sizes, runners and the mismatching (run, column, batch, scalar) entries."""

    sweep = expand(copy.deepcopy(spec))
    items = [(run, f"scenarios/{run.run_id}.yaml") for run in sweep.runs]
    chunks = plan_chunks(items, max_chunk=max_chunk)
    batch = {r["run_id"]: r for c in chunks for r in evaluate_chunk(c)}
    bad, runners = [], set()
    for run, path in items:
        got, want = batch[run.run_id], evaluate(run, path)
        runners.add((got["runner"], want["runner"]))
        if got.get("status") != "ok":
            bad.append((run.where, "status", got.get("status"), want.get("status")))
        for k in ("status", "success", "scenario_file", *NUMERIC):
            a, b = got.get(k), want.get(k)
            if a != b:
                bad.append((run.where, k, a, b))
    return {"chunks": sorted(len(c) for c in chunks), "tasks_per_chunk": sorted(
        len({it[0].task for it in c}) for c in chunks), "runs": len(batch), "runners": sorted(runners),
        "bad": bad[:10]}


def test_batch_rows_equal_scalar_rows():
    """evaluate_chunk (the batch path) gives every run exactly the row the scalar loop gives it, as
    the sweep's workers run it (EXACT_NUMPY_ENV: numpy's trigonometry = libm's; these short runs
    sit on the chained singularity's guard, where the last bit matters)."""
    from pathlib import Path

    from exact_numpy import run_exact

    here = Path(__file__).resolve().parent
    code = ("import sys, json\n"
            f"sys.path.insert(0, {str(here)!r})\n"
            "from test_sweep_rows import BATCH_SPEC, batch_vs_scalar_rows\n"
            "from car_tools.batch_run import numpy_matches_libm\n"
            "print(json.dumps({'exact': numpy_matches_libm(), **batch_vs_scalar_rows(BATCH_SPEC)}, default=str))\n")
    got = run_exact(code)
    assert got["chunks"] == [4, 4, 5, 5] and got["tasks_per_chunk"] == [1, 1, 1, 1]   # 2 groups of 9 runs
    assert got["runs"] == 18 and got["runners"] == [["batch", "scalar"]]
    if not got["exact"]:
        pytest.skip("numpy's trigonometry differs from libm here even with EXACT_NUMPY_ENV")
    assert got["bad"] == [], got["bad"]


def test_plan_chunks_groups_batchable_runs_and_splits_scalar_ones(monkeypatch):
    """Runs of one batch group share chunks (up to max_chunk); a strategy without a batch law (here
    MPC with its batch law taken away) goes in chunks of SCALAR_CHUNK, so the workers share its slow
    scalar runs; costliest first."""
    from car_control.strategies.mpc import Mpc
    from car_tools.sweep_rows import SCALAR_CHUNK

    monkeypatch.delattr(Mpc, "batch_command")
    spec = copy.deepcopy(BATCH_SPEC)
    spec["tasks"][1]["strategies"].append({"name": "mpc", "scenario": "path_circle_mpc"})
    spec["seeds"]["count"] = 4                    # 3 conditions x 4 seeds = 12 runs per pair
    items = [(run, "") for run in expand(spec).runs]
    chunks = plan_chunks(items, max_chunk=64)
    by = {}
    for c in chunks:
        by.setdefault(c[0][0].strategy, []).append(len(c))
        assert len({it[0].strategy for it in c}) == 1
    assert by["approxlin"] == [12] and by["rwf"] == [12]
    assert sorted(by["mpc"]) == [6, 6] and max(by["mpc"]) <= SCALAR_CHUNK
    assert sum(len(c) for c in chunks) == len(items)
    steps = [sum(it[0].scenario["duration"] for it in c) for c in chunks]
    assert steps == sorted(steps, reverse=True)
