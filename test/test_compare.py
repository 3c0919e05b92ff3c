"""car compare (car_tools/compare.py): synthetic run folders whose numbers are known in closed form,
the refusals, and one end-to-end comparison of two headless runs."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from car_tools import compare as C
from car_tools.cli import main
from car_tools.report import write_trajectory_csv
from car_tools.steered_point import steered_xy

CIRCLE = {"kind": "path", "curve": "circle", "params": {"radius": 3.0, "angular_velocity": 1.0 / 3.0}}


def _write_run(folder, arrays, reference, strategy, gains=None, vehicle_extra=None, metrics=None, duration=None):
    folder.mkdir(parents=True, exist_ok=True)
    t = arrays["t"]
    vehicle = {"model": "rear_drive", "wheelbase": 1.0, "profile": "ideal", **(vehicle_extra or {})}
    scenario = {"name": folder.name, "description": "synthetic run", "vehicle": vehicle,
                "initial_state": [float(arrays[k][0]) for k in ("x", "y", "theta", "phi")],
                "duration": float(duration if duration is not None else t[-1]),
                "control_period": float(t[1] - t[0]), "reference": reference,
                "strategy": {"name": strategy, "gains": gains or {}}}
    (folder / "scenario.yaml").write_text(yaml.safe_dump(scenario, sort_keys=False), encoding="utf-8")
    write_trajectory_csv(folder / "trajectory.csv", arrays)
    if metrics is not None:
        (folder / "metrics.json").write_text(json.dumps(metrics), encoding="utf-8")
    return folder


def _circle_arrays(radius_of_t, dt=0.01, duration=30.0, v2=0.0):
    """The rear axle at radius radius_of_t(t) around (0, 3), at angle t/3, heading along the tangent."""
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    a = t / 3.0
    r = radius_of_t(t)
    n = t.size
    return {"t": t, "x": r * np.sin(a), "y": 3.0 - r * np.cos(a), "theta": a, "phi": np.full(n, math.atan(1 / 3)),
            "v1": np.ones(n), "v2": np.full(n, v2)}


def test_constant_offset_from_the_circle_gives_rms_and_max_of_the_offset(tmp_path):
    # 0.1 m outside the circle for t < 10 s, then 0.01 m outside: RMS = max = 0.01 over the last
    # 10 s, converged (< 2 cm) at the first row with the small offset, t = 10 s.
    arrays = _circle_arrays(lambda t: np.where(t < 10.0, 3.1, 3.01), v2=0.5)
    run = C.compare_run(_write_run(tmp_path / "offset", arrays, CIRCLE, "input_scaling_path_following"))
    m = run.metrics
    assert m["steered_point"] == "rear_axle" and m["kind"] == "path" and m["profile"] == "ideal"
    assert m["rms_after"] == pytest.approx(0.01, abs=1e-5)
    assert m["max_after"] == pytest.approx(0.01, abs=1e-5)
    assert m["time_to_converge"] == pytest.approx(10.0, abs=1e-9)
    assert m["final_error"] == pytest.approx(0.01, abs=1e-5)
    # effort: v1 = 1 m/s, v2 = 0.5 rad/s held over 30 s -> integral of v2^2 = 0.25 * 30 = 7.5 rad^2/s
    assert m["rms_v1"] == pytest.approx(1.0) and m["rms_v2"] == pytest.approx(0.5)
    assert m["effort_v2"] == pytest.approx(7.5, rel=1e-9)
    assert m["saturated_fraction"] == 0.0 and m["guard_count"] == 0


def test_after_and_threshold_options_move_the_window_and_the_convergence_time(tmp_path):
    arrays = _circle_arrays(lambda t: np.where(t < 10.0, 3.1, 3.01))
    folder = _write_run(tmp_path / "offset", arrays, CIRCLE, "input_scaling_path_following")
    m = C.compare_run(folder, after=25.0, threshold=0.005).metrics
    # the last 25 s: 5 s (500 rows) at 0.1 m, 20 s (2001 rows) at 0.01 m, and never below 5 mm
    n_big, n_small = 500, 2001
    expected = math.sqrt((n_big * 0.1 ** 2 + n_small * 0.01 ** 2) / (n_big + n_small))
    assert m["rms_after"] == pytest.approx(expected, rel=1e-3)
    assert m["max_after"] == pytest.approx(0.1, abs=1e-5)
    assert m["time_to_converge"] is None


def test_front_axle_error_is_taken_at_the_front_axle():
    # rear axle at radius R, tangent heading: the front axle is l further along the tangent, at
    # radius sqrt(R^2 + l^2); with R = sqrt(3.01^2 - 1) it is 1 cm outside the circle.
    from car_tools.report import build_run_reference
    from car_tools.scenario import parse_scenario

    arrays = _circle_arrays(lambda t: np.full(t.shape, math.sqrt(3.01 ** 2 - 1.0)))
    sc = parse_scenario({"name": "s", "vehicle": {"wheelbase": 1.0}, "initial_state": [0, 0, 0, 0],
                         "duration": 30.0, "control_period": 0.01, "reference": CIRCLE,
                         "strategy": {"name": "input_scaling_path_following"}})
    ref = build_run_reference(sc)
    err_front, _ = C.error_signal(arrays, "path", ref, 1.0, "front_axle")
    err_rear, _ = C.error_signal(arrays, "path", ref, 1.0, "rear_axle")
    assert np.max(np.abs(err_front[100:] - 0.01)) < 1e-5
    assert np.max(np.abs(err_rear[100:] - (3.0 - math.sqrt(3.01 ** 2 - 1.0)))) < 1e-5


def test_steered_xy_front_axle_is_one_wheelbase_along_the_heading():
    x, y = steered_xy(np.array([1.0]), np.array([2.0]), np.array([math.pi / 2]), 2.5, "front_axle")
    assert x[0] == pytest.approx(1.0, abs=1e-12) and y[0] == pytest.approx(4.5)
    with pytest.raises(ValueError, match="steered point"):
        steered_xy(x, y, x, 1.0, "nose")


def test_goal_run_reports_decay_final_pose_and_closest_approach(tmp_path):
    # y = exp(-t) towards the origin: error e^{-t}; below 2 cm from the first row after ln 50 s.
    dt = 0.01
    t = np.arange(0.0, 10.0 + 0.5 * dt, dt)
    n = t.size
    arrays = {"t": t, "x": np.zeros(n), "y": np.exp(-t), "theta": np.zeros(n), "phi": np.zeros(n),
              "v1": np.zeros(n), "v2": np.zeros(n)}
    gains = {"task": "point"}
    folder = _write_run(tmp_path / "park", arrays, {"kind": "goal", "goal": [0.0, 0.0, 0.0]}, "smooth_time_varying",
                        gains, metrics={"run": {"runner": "headless", "guards": {"chained_singularity":
                                                                                 {"count": 3, "first_time": 1.0}}}})
    m = C.compare_run(folder, after=5.0).metrics
    first = t[np.exp(-t) < 0.02][0]
    assert first == pytest.approx(math.log(50.0), abs=dt)
    assert m["time_to_converge"] == pytest.approx(first)
    assert m["final_pose_error"]["y"] == pytest.approx(math.exp(-10.0))
    assert m["final_pose_error"]["x"] == 0.0
    assert m["min_error"] == pytest.approx(math.exp(-10.0)) and m["time_of_min"] == pytest.approx(10.0)
    w = t >= 5.0
    assert m["rms_after"] == pytest.approx(math.sqrt(np.mean(np.exp(-2 * t[w]))))
    assert m["max_after"] == pytest.approx(math.exp(-5.0))
    assert m["guard_count"] == 3 and m["runner"] == "headless"


def test_steering_at_its_limit_and_pushed_further_counts_as_saturated(tmp_path):
    # half of the rows hold phi at the 0.6 rad limit with v2 > 0 (pushing outwards), the other half
    # ask v2 beyond nothing: saturated fraction 1/2.
    dt = 0.01
    t = np.arange(0.0, 2.0, dt)
    n = t.size
    phi = np.where(np.arange(n) < n // 2, 0.6, 0.3)
    arrays = {"t": t, "x": np.zeros(n), "y": np.ones(n), "theta": np.zeros(n), "phi": phi,
              "v1": np.zeros(n), "v2": np.full(n, 0.2)}
    folder = _write_run(tmp_path / "sat", arrays, {"kind": "goal", "goal": [0.0, 0.0, 0.0]}, "smooth_time_varying",
                        {"task": "point"}, vehicle_extra={"actuators": {"steering_angle_limit": 0.6}})
    m = C.compare_run(folder).metrics
    assert m["saturated_fraction"] == pytest.approx(0.5)
    assert m["by_bound"]["steering_angle_limit"] == pytest.approx(0.5)


def test_a_folder_that_is_not_a_run_is_refused_with_its_name(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="not a run folder"):
        C.compare_run(tmp_path / "empty")
    with pytest.raises(ValueError, match="not a folder"):
        C.compare_run(tmp_path / "missing")
    assert main(["compare", str(tmp_path / "empty")]) == 2
    assert "empty" in capsys.readouterr().err
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "trajectory.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    (bad / "scenario.yaml").write_text("name: bad\n", encoding="utf-8")
    with pytest.raises(ValueError, match="bad"):
        C.compare_run(bad)
    arrays = _circle_arrays(lambda t: np.full(t.shape, 3.0))
    folder = _write_run(tmp_path / "ok", arrays, CIRCLE, "input_scaling_path_following")
    with pytest.raises(ValueError, match="--after"):
        C.compare_runs([folder], after=float("nan"))
    with pytest.raises(ValueError, match="--threshold"):
        C.compare_runs([folder], threshold=0.0)


def test_outputs_table_json_and_figures(tmp_path, capsys):
    a = _write_run(tmp_path / "runs" / "a", _circle_arrays(lambda t: np.full(t.shape, 3.01)), CIRCLE,
                   "input_scaling_path_following")
    b = _write_run(tmp_path / "runs" / "b", _circle_arrays(lambda t: np.full(t.shape, 2.98)), CIRCLE,
                   "smooth_time_varying", {"task": "path"})
    out = tmp_path / "cmp"
    assert main(["compare", str(a), str(b), "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert table.count("\n| a |") + table.count("\n| b |") == 2
    for name in ("compare.md", "compare.json", "compare_paths.png", "compare_errors.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0
    data = json.loads((out / "compare.json").read_text(encoding="utf-8"))
    by = {r["label"]: r for r in data["runs"]}
    assert by["a"]["rms_after"] == pytest.approx(0.01, abs=1e-5)
    assert by["b"]["rms_after"] == pytest.approx(0.02, abs=1e-5)
    assert by["b"]["strategy"] == "smooth_time_varying"


def test_two_headless_runs_end_to_end(tmp_path):
    from car_tools.headless import run_headless
    from car_tools.scenario import load_scenario

    folders = []
    for name in ("path_circle_input_scaling_path_following", "park_nonsmooth_time_varying"):
        sc = load_scenario(name, ["duration=12.0"])
        res = run_headless(sc, tmp_path / name, figures=False)
        folders.append(res.out_dir)
    runs = C.compare_runs(folders, after=2.0)
    circle, park = runs
    arr = np.loadtxt(folders[0] / "trajectory.csv", delimiter=",", skiprows=1)
    x, y = arr[:, 1], arr[:, 2]
    d = np.abs(np.hypot(x, y - 3.0) - 3.0)[arr[:, 0] >= arr[-1, 0] - 2.0]
    assert circle.metrics["rms_after"] == pytest.approx(math.sqrt(np.mean(d ** 2)), rel=1e-3, abs=1e-6)
    assert circle.metrics["rows"] == 12001   # 12 s at 1 ms, both ends
    fe = park.metrics["final_pose_error"]
    assert fe["cartesian"] == pytest.approx(math.hypot(fe["x"], fe["y"]))
    assert park.metrics["kind"] == "goal" and park.metrics["steered_point"] == "rear_axle"
    table = C.markdown_table(runs)
    assert "path_circle_input_scaling_path_following" in table and "Final pose error" in table
