"""Run outputs and ``car report``: from a run folder, and from a bag (exporter stubbed here)."""
from __future__ import annotations

import json
import math
import sys
import types

import numpy as np
import pytest

from car_tools import cli
from car_tools.report import COLUMNS, read_trajectory_csv, write_run_outputs, write_trajectory_csv
from car_tools.report_cmd import load_run
from car_tools.scenario import parse_scenario

GOAL_SCENARIO = {"name": "park", "vehicle": {"wheelbase": 1.0}, "initial_state": [-1.0, 0.5, 0.2, 0.0],
                 "duration": 4.0, "control_period": 0.01, "reference": {"kind": "goal", "goal": [0.0, 0.0, 0.0]},
                 "strategy": {"name": "smooth_time_varying"}}


def _arrays(n=401):
    t = np.arange(n) * 0.01
    e = np.exp(-t)
    # theta crosses pi: the csv must hold it unwrapped
    return {"t": t, "x": -e, "y": 0.5 * e, "theta": (math.pi - 0.5 + t) % (2 * math.pi) - math.pi,
            "phi": 0.1 * e, "v1": np.sin(3 * t), "v2": np.cos(3 * t) / 3.0}


def test_csv_round_trip_is_exact(tmp_path):
    a = _arrays()
    a["x"][3] = 0.1 + 0.2  # a float whose shortest repr has 17 digits
    write_trajectory_csv(tmp_path / "t.csv", a)
    b = read_trajectory_csv(tmp_path / "t.csv")
    for c in COLUMNS:
        np.testing.assert_array_equal(a[c], b[c])
    (tmp_path / "bad.csv").write_text("t,x,y\n0,0,0\n")
    with pytest.raises(ValueError, match="columns"):
        read_trajectory_csv(tmp_path / "bad.csv")


def test_write_run_outputs_and_report_from_the_folder(tmp_path, capsys):
    scenario = parse_scenario(GOAL_SCENARIO)
    run = tmp_path / "run"
    metrics = write_run_outputs(run, _arrays(), scenario, extra={"runner": "test"})
    assert metrics["kind"] == "goal" and metrics["run"] == {"runner": "test"}
    assert set(metrics["files"]) == {"trajectory.csv", "scenario.yaml", "metrics.json", "motion.png",
                                     "states.png", "inputs.png"}
    theta = read_trajectory_csv(run / "trajectory.csv")["theta"]
    assert np.all(np.diff(theta) > 0) and theta[-1] > math.pi  # unwrapped
    for png in ("motion.png", "states.png", "inputs.png"):
        (run / png).unlink()
    assert cli.main(["report", str(run)]) == 0
    assert "car report: wrote" in capsys.readouterr().out
    again = json.loads((run / "metrics.json").read_text())
    assert (run / "motion.png").is_file()
    assert again["final_error"] == metrics["final_error"]
    assert again["v1_sign_changes"]["count"] == 3  # sin(3t) over 4 s: pi/3, 2pi/3, pi


def test_trajectory_run_outputs_have_errors_figure(tmp_path):
    pytest.importorskip("car_control.reference.flat_output")
    data = {"name": "line", "vehicle": {"wheelbase": 1.0}, "initial_state": [0.0, 0.1, 0.0, 0.0],
            "duration": 2.0, "control_period": 0.01,
            "reference": {"kind": "trajectory", "curve": "line", "params": {"speed": 1.0}},
            "strategy": {"name": "approximate_linearization"}}
    t = np.arange(201) * 0.01
    arrays = {"t": t, "x": t.copy(), "y": 0.1 * np.exp(-t), "theta": np.zeros_like(t), "phi": np.zeros_like(t),
              "v1": np.ones_like(t), "v2": np.zeros_like(t)}
    m = write_run_outputs(tmp_path, arrays, parse_scenario(data))
    assert "errors.png" in m["files"]
    assert m["initial_error"]["y"] == pytest.approx(-0.1)
    assert m["final_error"]["x"] == pytest.approx(0.0, abs=1e-12)


def test_report_from_a_bag_uses_the_scenario_beside_it(tmp_path, monkeypatch):
    scenario = parse_scenario(GOAL_SCENARIO)
    run = tmp_path / "run"
    write_run_outputs(run, _arrays(), scenario, figures=False)
    (run / "trajectory.csv").unlink()
    (run / "metrics.json").unlink()
    bag = run / "park"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (bag / "park_0.mcap").write_bytes(b"")
    calls = []
    fake = types.ModuleType("car_bag.export")

    def trajectory_from_bag(path):
        calls.append(str(path))
        return _arrays()

    fake.trajectory_from_bag = trajectory_from_bag
    monkeypatch.setitem(sys.modules, "car_bag.export", fake)
    arrays, found, out = load_run(bag / "park_0.mcap")
    assert found == scenario and out == run
    assert cli.main(["report", str(bag), "--no-figures"]) == 0
    assert calls == [str(bag / "park_0.mcap"), str(bag)]
    m = json.loads((run / "metrics.json").read_text())
    assert m["kind"] == "goal"
    assert (run / "trajectory.csv").is_file()


def test_report_without_a_scenario_reports_the_inputs(tmp_path, capsys):
    write_trajectory_csv(tmp_path / "trajectory.csv", _arrays())
    assert cli.main(["report", str(tmp_path)]) == 0
    assert "inputs only" in capsys.readouterr().out
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["kind"] is None and m["inputs"]["max_abs_v1"]["value"] == pytest.approx(1.0, abs=1e-3)


def test_report_refuses_other_paths(tmp_path):
    assert cli.main(["report", str(tmp_path)]) == 2


def test_report_keeps_what_it_did_not_compute(tmp_path, capsys):
    # Issue 9, finding 3: car report RUN_DIR rewrote metrics.json without its run block.
    run = tmp_path / "run"
    extra = {"runner": "ros", "complete": False, "incomplete": "controller died", "wall_time_s": 3.5}
    first = write_run_outputs(run, _arrays(), parse_scenario(GOAL_SCENARIO), figures=False, extra=extra)
    (run / "metrics.json").write_text(json.dumps({**first, "note": "added by hand"}))
    assert cli.main(["report", str(run), "--no-figures"]) == 0
    again = json.loads((run / "metrics.json").read_text())
    assert again["run"] == extra
    assert again["note"] == "added by hand"
    assert again["final_error"] == first["final_error"]
    assert set(first["files"]) <= set(again["files"])


@pytest.mark.parametrize("content", [b"", b"garbage", b"\x89MCAP0\r\n" + b"\x01" * 40])
def test_report_of_a_damaged_bag_is_one_line(content, tmp_path, capsys):
    scenario = parse_scenario(GOAL_SCENARIO)
    run = tmp_path / "run"
    write_run_outputs(run, _arrays(), scenario, figures=False)
    (run / "trajectory.csv").unlink()
    (run / "bag").mkdir()
    (run / "bag" / "bag_0.mcap").write_bytes(content)
    assert cli.main(["report", str(run / "bag" / "bag_0.mcap"), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
