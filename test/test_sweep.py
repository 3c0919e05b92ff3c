"""``car sweep`` (car_tools/sweep_spec.py, car_tools/sweep.py): expansion, ids, reproduction, resume, limit, errors."""
from __future__ import annotations

import copy
import csv

import pytest

from car_tools.sweep import RUNS_CSV, read_rows, run_sweep
from car_tools.sweep_spec import expand, run_id
from car_tools.sweep_summary import write_summary

SPEC = {
    "description": "a tiny sweep for the tests",
    "set": {"duration": 0.3},
    "tasks": [
        {"name": "circle", "scenario": "fig12_dynfl_circle",
         "strategies": [{"name": "dynfl", "strategy": "dynamic_feedback_linearization"},
                        {"name": "staticfl", "strategy": "static_feedback_linearization"}]},
        {"name": "path", "success": {"metric": "final_error", "threshold": 0.6},
         "strategies": [{"name": "pp", "scenario": "path_circle_pure_pursuit"}]},
    ],
    "nonidealities": {"rate": {"slow": {"vehicle.actuators.steering_rate_limit": 1.0}},
                      "delay": {"a": {"vehicle.actuators.command_delay": 0.01},
                                "b": {"vehicle.actuators.command_delay": 0.05}}},
    "seeds": {"count": 2, "perturbation": {"x": 0.1, "y": 0.1, "theta": 0.1}},
}


def test_expansion_is_complete_and_deterministic():
    a, b = expand(copy.deepcopy(SPEC)), expand(copy.deepcopy(SPEC))
    pairs, conditions, seeds = 3, 1 + 1 + 2, 2
    assert len(a.runs) == pairs * conditions * seeds
    assert [r.run_id for r in a.runs] == [r.run_id for r in b.runs]
    assert len({r.run_id for r in a.runs}) == len(a.runs)
    assert a.varied_keys == ["vehicle.actuators.steering_rate_limit", "vehicle.actuators.command_delay"]
    first = a.runs[0]
    assert (first.task, first.strategy, first.condition, first.seed) == ("circle", "dynfl", "ideal", 0)
    assert first.start_offset == (0.0, 0.0, 0.0, 0.0)
    moved = a.runs[1]
    assert moved.seed == 1 and any(abs(o) > 0 for o in moved.start_offset)
    assert all(abs(o) <= 0.1 for o in moved.start_offset)


def test_run_id_is_the_hash_of_the_scenario():
    run = expand(copy.deepcopy(SPEC)).runs[3]
    assert run.run_id == run_id(run.scenario)
    changed = copy.deepcopy(dict(run.scenario))
    changed["duration"] = 0.31
    assert run_id(changed) != run.run_id
    spec = copy.deepcopy(SPEC)
    spec["set"] = {"duration": 0.31}
    assert expand(spec).runs[3].run_id != run.run_id


def _rows(out):
    with open(out / RUNS_CSV, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_limit_resume_and_reproduction(tmp_path):
    from car_tools.headless import run_headless
    from car_tools.scenario import load_scenario

    sweep = expand(copy.deepcopy(SPEC))
    done, skipped, _ = run_sweep(sweep, tmp_path, limit=2, workers=1, progress=False)
    assert (done, skipped) == (2, 0)
    assert [r["run_id"] for r in _rows(tmp_path)] == [r.run_id for r in sweep.runs[:2]]
    done, skipped, _ = run_sweep(sweep, tmp_path, limit=3, workers=1, progress=False)
    assert (done, skipped) == (1, 2)
    rows = _rows(tmp_path)
    assert [r["run_id"] for r in rows] == [r.run_id for r in sweep.runs[:3]]
    assert all(r["status"] == "ok" for r in rows)
    row = rows[1]
    scenario = load_scenario(str(tmp_path / row["scenario_file"]))
    result = run_headless(scenario, None, figures=False)
    for col, key in (("final_x", "x"), ("final_y", "y"), ("final_theta", "theta"), ("final_phi", "phi")):
        assert float(row[col]) == pytest.approx(float(result.arrays[key][-1]), abs=1e-12)
    md = write_summary(tmp_path, read_rows(tmp_path / RUNS_CSV), sweep)[0]
    assert "| **winner** |" in md.read_text(encoding="utf-8")


def test_car_run_reproduces_a_scenario_file(tmp_path):
    from car_tools.cli import main
    from car_tools.report import read_trajectory_csv

    sweep = expand(copy.deepcopy(SPEC))
    run_sweep(sweep, tmp_path / "sweep", limit=1, workers=1, progress=False)
    row = _rows(tmp_path / "sweep")[0]
    out = tmp_path / "run"
    assert main(["run", str(tmp_path / "sweep" / row["scenario_file"]), "--headless", "--no-figures",
                 "--out", str(out)]) == 0
    traj = read_trajectory_csv(out / "trajectory.csv")
    assert float(traj["x"][-1]) == pytest.approx(float(row["final_x"]), abs=1e-9)
    assert float(traj["y"][-1]) == pytest.approx(float(row["final_y"]), abs=1e-9)


@pytest.mark.parametrize("edit, where", [
    (lambda s: s["tasks"][0]["strategies"][0].update(gains={"k_q": 1.0}), "task circle, strategy dynfl"),
    (lambda s: s["nonidealities"]["delay"].update(c={"vehicle.actuators.command_delya": 0.1}),
     "task circle, strategy dynfl, delay=c, seed 0"),
    (lambda s: s["nonidealities"]["delay"].update(c={"vehicle.actuators.command_delay": -1.0}),
     "task circle, strategy dynfl, delay=c, seed 0"),
    (lambda s: s["tasks"][1].update(success={"metric": "nope"}), "task path: success"),
    (lambda s: s.update(seeds={"count": 0}), "seeds"),
    (lambda s: s["tasks"][1]["strategies"][0].update(scenario="no_such_scenario"), "task path, strategy pp"),
])
def test_a_bad_spec_is_refused_naming_where(edit, where):
    spec = copy.deepcopy(SPEC)
    edit(spec)
    with pytest.raises(ValueError) as info:
        expand(spec)
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(f"sweep: {where}")
