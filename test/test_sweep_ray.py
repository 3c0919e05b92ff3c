"""``car sweep --executor ray`` (car_tools/sweep_ray.py): Ray tasks give the local executor's rows.

The tests that start Ray (a local single-node Ray: ``map_chunks(address=None)``) skip only when Ray
is not importable; scripts/setup.sh installs the ``[ray]`` extra, so they run in CI.
"""
from __future__ import annotations

import csv
import dataclasses
import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from car_tools.batch_run import EXACT_NUMPY_ENV
from car_tools.sweep import RUNS_CSV, run_sweep
from car_tools.sweep import map_chunks as local_map_chunks
from car_tools.sweep_ray import INSTALL_HINT, RayNotInstalledError, map_chunks
from car_tools.sweep_rows import evaluate_chunk
from car_tools.sweep_spec import expand

ROOT = Path(__file__).resolve().parents[1]
needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                               reason=f"ray is not installed ({INSTALL_HINT}; scripts/setup.sh installs it)")


def _short_benchmark(duration: float):
    """config/sweeps/benchmark.yaml with every run cut to ``duration`` s and one seed per condition."""
    spec = yaml.safe_load((ROOT / "config" / "sweeps" / "benchmark.yaml").read_text(encoding="utf-8"))
    for task in spec["tasks"]:
        task.setdefault("set", {})["duration"] = duration
        if "after" in task.get("success", {}):
            task["success"]["after"] = duration / 2
    spec["seeds"]["count"] = 1
    return expand(spec)


def _items(sweep, n: int | None = None):
    """One run per task x strategy pair (the benchmark's 19), each under another condition."""
    pairs: dict[tuple[str, str], list] = {}
    for run in sweep.runs:
        pairs.setdefault((run.task, run.strategy), []).append(run)
    runs = [rs[i % len(rs)] for i, rs in enumerate(pairs.values())][:n]
    return [(run, f"scenarios/{run.run_id}.yaml") for run in runs]


def _same(a: dict, b: dict) -> list[str]:
    """The columns (but ``loop_seconds``) where two rows differ (NaN equals NaN)."""
    return [k for k in sorted(set(a) | set(b)) if k != "loop_seconds" and repr(a.get(k)) != repr(b.get(k))]


@needs_ray
def test_map_chunks_gives_the_rows_of_the_local_path_and_stops_ray():
    import ray

    items = _items(_short_benchmark(0.5))
    assert len({(r.task, r.strategy) for r, _ in items}) == 19 and len({r.condition for r, _ in items}) == 9
    chunks = [items[i:i + 3] for i in range(0, len(items), 3)]
    local = [row for rows in local_map_chunks(chunks, workers=1) for row in rows]   # spawned, EXACT_NUMPY_ENV
    assert [row["status"] for row in local] == ["ok"] * len(items)
    got = list(map_chunks(evaluate_chunk, chunks, num_cpus=2,
                          runtime_env={"env_vars": dict(EXACT_NUMPY_ENV)}))
    assert not ray.is_initialized()
    ids = [[run.run_id for run, _ in chunk] for chunk in chunks]
    assert sorted([row["run_id"] for row in rows] for rows in got) == sorted(ids)  # each chunk in its order
    by_id = {row["run_id"]: row for rows in got for row in rows}
    for row in local:
        assert _same(row, by_id[row["run_id"]]) == [], row["run_id"]
    assert all(math.isfinite(row["final_x"]) for row in local)


@needs_ray
def test_an_error_in_a_task_is_raised_and_ray_is_stopped():
    import ray

    def where_or_fail(chunk):
        if chunk[0] == "fail":
            raise ZeroDivisionError("chunk failed")
        import ray as worker_ray

        return [{"node_ip": worker_ray.util.get_node_ip_address(), "chunk": list(chunk)}]

    rows = []
    with pytest.raises(ZeroDivisionError, match="chunk failed"):
        for chunk_rows in map_chunks(where_or_fail, [["a"], ["fail"]], num_cpus=1, max_in_flight=1):
            rows.extend(chunk_rows)
    assert rows == [{"node_ip": "127.0.0.1", "chunk": ["a"]}]  # the local Ray stays on the loopback
    assert not ray.is_initialized()


@needs_ray
def test_run_sweep_with_ray_writes_the_local_executors_csv(tmp_path):
    short = _short_benchmark(0.5)
    sweep = dataclasses.replace(short, runs=[run for run, _ in _items(short, 5)])
    tables = {}
    for executor in ("local", "ray"):
        done, skipped, _ = run_sweep(sweep, tmp_path / executor, workers=2 if executor == "ray" else 1,
                                     progress=False, executor=executor)
        assert (done, skipped) == (5, 0)
        with open(tmp_path / executor / RUNS_CSV, newline="", encoding="utf-8") as fh:
            tables[executor] = [{k: v for k, v in r.items() if k != "loop_seconds"} for r in csv.DictReader(fh)]
    assert [r["status"] for r in tables["local"]] == ["ok"] * 5
    assert tables["ray"] == tables["local"]
    assert run_sweep(sweep, tmp_path / "ray", workers=2, progress=False, executor="ray")[:2] == (0, 5)  # resume


def test_without_ray_the_error_names_the_extra(monkeypatch, tmp_path, capsys):
    from car_tools.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(RayNotInstalledError, match=r"pip install '\.\[ray\]'"):
        map_chunks(evaluate_chunk, [])
    spec = tmp_path / "tiny.yaml"
    spec.write_text(yaml.safe_dump(TINY), encoding="utf-8")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--executor", "ray", "--no-progress"]) == 2
    assert INSTALL_HINT in capsys.readouterr().err


def test_bad_arguments_are_refused(tmp_path, capsys):
    from car_tools.cli import main

    with pytest.raises(ValueError, match="num_cpus is for the local Ray"):
        map_chunks(evaluate_chunk, [], address="127.0.0.1:6379", num_cpus=2)
    with pytest.raises(ValueError, match="num_cpus must be >= 1"):
        map_chunks(evaluate_chunk, [], num_cpus=0)
    spec = tmp_path / "tiny.yaml"
    spec.write_text(yaml.safe_dump(TINY), encoding="utf-8")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--address", "auto"]) == 2
    assert "--address is for --executor ray" in capsys.readouterr().err


TINY = {"description": "one short run", "set": {"duration": 0.2},
        "tasks": [{"name": "circle", "scenario": "fig12_dynfl_circle",
                   "strategies": [{"name": "dynfl", "strategy": "dynamic_feedback_linearization"}]}],
        "seeds": {"count": 1}}


def test_the_local_executor_never_imports_ray(tmp_path):
    spec = tmp_path / "tiny.yaml"
    spec.write_text(yaml.safe_dump(TINY), encoding="utf-8")
    code = ("import sys; from car_tools.cli import main; "
            f"rc = main(['sweep', {str(spec)!r}, '--out', {str(tmp_path / 'out')!r}, '--workers', '1', "
            "'--no-progress']); "
            "print(rc, sorted(m for m in sys.modules if m == 'ray' or m.startswith(('ray.', 'car_tools.sweep_ray'))))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert result.stdout.split("\n")[-2] == "0 []", result.stdout + result.stderr
    assert (tmp_path / "out" / RUNS_CSV).is_file()
