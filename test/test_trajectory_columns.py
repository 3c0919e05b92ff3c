"""The reference and error columns of trajectory.csv (car_tools/trajectory_columns.py, report.py)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from car_tools import metrics as M
from car_tools.report import (
    COLUMNS,
    analyse,
    build_run_reference,
    read_trajectory_csv,
    write_run_outputs,
    write_trajectory_csv,
)
from car_tools.scenario import load_scenario, parse_scenario
from car_tools.steered_point import steered_point_of, steered_xy
from car_tools.trajectory_columns import KIND_COLUMNS, path_coordinates

GOAL_SCENARIO = {"name": "park", "vehicle": {"wheelbase": 1.0}, "initial_state": [-1.0, 0.5, 0.2, 0.0],
                 "duration": 2.0, "control_period": 0.01, "reference": {"kind": "goal", "goal": [0.5, -0.2, 0.3]},
                 "strategy": {"name": "smooth_time_varying"}}


def _arrays(t, x, y, theta):
    n = t.size
    return {"t": t, "x": x, "y": y, "theta": theta, "phi": 0.05 * np.sin(t), "v1": np.full(n, 1.0),
            "v2": 0.1 * np.cos(t)}


def _circle_arrays(duration=2.0, dt=0.001, radius=3.5):
    """Near the circle of radius 3 around (0, 3), counter-clockwise from (0, -0.5)."""
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    a = t / 3.0
    return _arrays(t, radius * np.sin(a), 3.0 - radius * np.cos(a), a + 0.01)


def _header(path):
    with open(path, encoding="utf-8") as fh:
        return fh.readline().strip().split(",")


def test_old_columns_are_the_same_bytes_with_or_without_extras(tmp_path):
    a = _circle_arrays(0.1)
    a["x"][3] = 0.1 + 0.2
    a["y"][4] = float("nan")
    write_trajectory_csv(tmp_path / "old.csv", a)
    write_trajectory_csv(tmp_path / "new.csv", a, {"s": a["t"] * 2.0, "d": -a["x"], "theta_p": a["theta"]})
    old = (tmp_path / "old.csv").read_bytes().split(b"\n")
    new = (tmp_path / "new.csv").read_bytes().split(b"\n")
    assert len(old) == len(new) and [b",".join(line.split(b",")[:7]) for line in new] == old
    assert b"\r" not in (tmp_path / "new.csv").read_bytes()
    b = read_trajectory_csv(tmp_path / "new.csv")
    assert list(b) == list(COLUMNS) + ["s", "d", "theta_p"]
    np.testing.assert_array_equal(b["x"], a["x"])
    np.testing.assert_array_equal(b["s"], a["t"] * 2.0)
    assert list(read_trajectory_csv(tmp_path / "old.csv")) == list(COLUMNS)  # files of earlier runs
    with pytest.raises(ValueError, match="duplicate"):
        write_trajectory_csv(tmp_path / "dup.csv", a, {"x": a["x"]})
    with pytest.raises(ValueError, match="lengths"):
        write_trajectory_csv(tmp_path / "len.csv", a, {"s": a["x"][:-1]})


def test_reader_refusals(tmp_path):
    (tmp_path / "a.csv").write_text("x,t,y,theta,phi,v1,v2\n0,0,0,0,0,0,0\n")
    with pytest.raises(ValueError, match="start with"):
        read_trajectory_csv(tmp_path / "a.csv")
    (tmp_path / "b.csv").write_text("t,x,y,theta,phi,v1,v2,s,s\n0,0,0,0,0,0,0,1,1\n")
    with pytest.raises(ValueError, match="each once"):
        read_trajectory_csv(tmp_path / "b.csv")
    (tmp_path / "c.csv").write_text("t,x,y,theta,phi,v1,v2,s\n0,0,0,0,0,0,0\n")
    with pytest.raises(ValueError, match="columns"):
        read_trajectory_csv(tmp_path / "c.csv")


def test_goal_columns_are_the_goal_errors(tmp_path):
    scenario = parse_scenario(GOAL_SCENARIO)
    t = np.arange(201) * 0.01
    a = _arrays(t, -np.exp(-t), 0.5 * np.exp(-t), 0.2 * np.exp(-t) + 3.0)
    write_run_outputs(tmp_path, a, scenario, figures=False)
    assert _header(tmp_path / "trajectory.csv") == list(COLUMNS) + list(KIND_COLUMNS[M.ReferenceKind.GOAL])
    b = read_trajectory_csv(tmp_path / "trajectory.csv")
    err = M.goal_errors({**a, "theta": np.unwrap(a["theta"])}, (0.5, -0.2, 0.3))
    for col, key in zip(("x_g", "y_g", "theta_g", "phi_g", "dist_g"), ("x", "y", "theta", "phi", "cartesian")):
        np.testing.assert_array_equal(b[col], err[key])
    assert b["dist_g"][-1] == pytest.approx(math.hypot(b["x_g"][-1], b["y_g"][-1]))


def test_trajectory_columns_are_reference_and_errors(tmp_path):
    scenario = load_scenario("default", ["duration=0.5"])
    t = np.arange(501) * 0.001
    a = _arrays(t, 0.1 * t - 0.2, -0.2 + 0.0 * t, 0.3 * t)
    metrics = write_run_outputs(tmp_path, a, scenario, figures=False)
    assert _header(tmp_path / "trajectory.csv") == list(COLUMNS) + list(KIND_COLUMNS[M.ReferenceKind.TRAJECTORY])
    b = read_trajectory_csv(tmp_path / "trajectory.csv")
    ref = M.reference_states(build_run_reference(scenario), t, scenario.vehicle.wheelbase)
    for k in ("x", "y", "theta", "phi", "v1", "v2"):
        np.testing.assert_array_equal(b[f"{k}_d"], ref[k])
    np.testing.assert_array_equal(b["e_x"], ref["x"] - b["x"])
    np.testing.assert_array_equal(b["e_y"], ref["y"] - b["y"])
    assert metrics["final_error"]["cartesian"] == b["e_xy"][-1]
    assert metrics["final_error"]["theta"] == b["e_theta"][-1]


@pytest.mark.parametrize("name", ["path_circle_stanley", "path_circle_lqr"])
def test_path_columns_and_metrics_match_the_metrics_module(tmp_path, name):
    scenario = load_scenario(name)  # the whole circle (30 s at 1/3 rad/s), the rows only its start
    reference = build_run_reference(scenario)
    a = _circle_arrays()
    a["theta"] = np.unwrap(a["theta"])
    metrics, plot = analyse(a, scenario, reference)
    point = steered_point_of(scenario.strategy.name)
    want_m, want_plot = M.analyse_run(a, scenario.reference.kind, reference, scenario.vehicle.wheelbase,
                                      steered_point=point)
    assert json.dumps(metrics) == json.dumps(want_m)  # same numbers, same key order
    for k in ("d", "theta_p"):
        np.testing.assert_array_equal(plot["err"][k], want_plot["err"][k])
    write_run_outputs(tmp_path, a, scenario, reference, figures=False)
    b = read_trajectory_csv(tmp_path / "trajectory.csv")
    assert _header(tmp_path / "trajectory.csv") == list(COLUMNS) + ["s", "d", "theta_p"]
    np.testing.assert_array_equal(b["d"], want_plot["err"]["d"])
    # the rear axle runs 0.5 m outside the circle (d < 0: right of the counter-clockwise tangent)
    x, y = steered_xy(a["x"], a["y"], a["theta"], 1.0, point)
    np.testing.assert_allclose(-b["d"], np.hypot(x, y - 3.0) - 3.0, atol=1e-3)
    # s: arc length along the circle from its start (0, 0), 3 m per rad
    np.testing.assert_allclose(b["s"], 3.0 * np.arctan2(x, 3.0 - y), atol=1e-3)


def test_path_with_cusps_s_runs_along_the_segments():
    scenario = load_scenario("park_reeds_shepp", ["duration=1.0"])
    path = build_run_reference(scenario)
    segments = path.segments
    assert len(segments) >= 2
    # points on each segment: s is the segment's start plus the lengths before it
    offsets = np.concatenate([[0.0], np.cumsum([seg.length for seg in segments])])
    xs, ys, want = [], [], []
    for k, seg in enumerate(segments):
        for frac in (0.3, 0.6):
            s = seg.s[0] + frac * seg.length
            px, py = seg.evaluate(s)[:2]
            xs.append(px)
            ys.append(py)
            want.append(offsets[k] + frac * seg.length)
    arrays = {"x": np.array(xs), "y": np.array(ys), "theta": np.zeros(len(xs))}
    got = path_coordinates(arrays, path)
    err = M.path_errors(arrays, path)
    np.testing.assert_array_equal(got["d"], err["d"])
    np.testing.assert_array_equal(got["theta_p"], err["theta_p"])
    np.testing.assert_allclose(got["s"], want, atol=1e-6)
    assert np.all(np.abs(got["d"]) < 1e-6)
