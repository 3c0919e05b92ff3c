"""Run metrics on synthetic trajectories whose answers are known in closed form."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from car_control.reference.types import Goal
from car_tools import metrics as M
from car_tools.steered_point import steered_xy


class _Circle:
    """Analytic circle x = R sin(wt), y = R (1 - cos(wt)) as a trajectory reference."""

    def __init__(self, radius=2.0, w=0.5):
        self.R, self.w = radius, w

    def sample(self, t):
        from car_control.reference.types import FlatOutputSample
        R, w = self.R, self.w
        s, c = math.sin(w * t), math.cos(w * t)
        return FlatOutputSample(R * s, R * (1 - c), R * w * c, R * w * s, -R * w * w * s, R * w * w * c,
                                -R * w ** 3 * c, -R * w ** 3 * s)


def _arrays(t, x, y, theta, phi, v1, v2):
    return {"t": t, "x": x, "y": y, "theta": theta, "phi": phi, "v1": v1, "v2": v2}


def test_reference_states_of_a_circle_follow_21_to_24():
    pytest.importorskip("car_control.reference.flat_output")
    t = np.linspace(0.0, 20.0, 2001)
    ref = M.reference_states(_Circle(2.0, 0.5), t, wheelbase=0.5)
    np.testing.assert_allclose(ref["v1"], 1.0, atol=1e-12)                 # v_d1 = R w
    np.testing.assert_allclose(ref["v2"], 0.0, atol=1e-12)                 # v_d2 = 0
    np.testing.assert_allclose(ref["phi"], math.atan(0.5 / 2.0), atol=1e-12)  # phi_d = atan(l/R)
    np.testing.assert_allclose(ref["theta"], 0.5 * t, atol=1e-12)          # unwrapped heading
    np.testing.assert_allclose(ref["x"], 2.0 * np.sin(0.5 * t), atol=1e-12)


def _tracking_case():
    t = np.arange(0, 10001) * 1e-3
    ref = {"x": t.copy(), "y": np.zeros_like(t), "theta": np.zeros_like(t), "phi": np.zeros_like(t),
           "v1": np.ones_like(t), "v2": np.zeros_like(t)}
    ey = 0.5 * np.exp(-2.0 * t)            # error reference - actual in y
    arrays = _arrays(t, t.copy(), -ey, np.zeros_like(t), np.zeros_like(t), 1.0 + 3.0 * ey, np.zeros_like(t))
    return t, ref, arrays


def test_trajectory_metrics_on_an_exponential_error():
    t, ref, arrays = _tracking_case()
    m = M.trajectory_metrics(arrays, ref)
    # 0.5 exp(-2 t) < 0.01 from t = ln(50)/2 = 1.956 s (first sample beyond it)
    assert m["time_to_converge"] == pytest.approx(math.log(50.0) / 2.0, abs=1.5e-3)
    assert m["peak_error"]["y"] == {"value": 0.5, "time": 0.0}
    assert m["final_error"]["y"] == pytest.approx(0.5 * math.exp(-20.0))
    assert m["transient_peak_error"]["y"] == 0.0  # never changes sign
    assert m["inputs"]["max_abs_v1"]["value"] == pytest.approx(2.5)
    dev = m["inputs_minus_feedforward_after_convergence"]
    assert dev["max_abs_v1_minus_feedforward"] == pytest.approx(0.03, rel=2e-3)  # 3 x 0.01 at convergence
    dev1 = m["inputs_minus_feedforward_1s_after_convergence"]
    assert dev1["max_abs_v1_minus_feedforward"] == pytest.approx(0.03 * math.exp(-2.0), rel=5e-3)
    assert dev1["relative_v1"] == pytest.approx(dev1["max_abs_v1_minus_feedforward"])


def test_trajectory_metrics_report_no_convergence_when_the_error_stays():
    t, ref, arrays = _tracking_case()
    arrays["y"] = arrays["y"] - 0.02
    m = M.trajectory_metrics(arrays, ref)
    assert m["time_to_converge"] is None
    assert m["inputs_minus_feedforward_after_convergence"] is None
    json.dumps(M.json_safe(m), allow_nan=False)


def test_heading_error_is_wrapped():
    t = np.array([0.0, 1.0])
    ref = {k: np.zeros(2) for k in ("x", "y", "theta", "phi", "v1", "v2")}
    ref["theta"] = np.array([math.pi - 0.1, 2 * math.pi])
    arrays = _arrays(t, np.zeros(2), np.zeros(2), np.array([-math.pi + 0.1, 0.0]),
                     np.zeros(2), np.zeros(2), np.zeros(2))
    err = M.tracking_errors(arrays, ref)
    np.testing.assert_allclose(err["theta"], [-0.2, 0.0], atol=1e-12)


def test_overshoot_peak_and_settle_time():
    v = np.array([1.0, 0.5, -0.3, -0.6, 0.2, 0.0])
    assert M.overshoot_peak(v) == 0.6
    t = np.arange(6.0)
    assert M.settle_time(t, np.abs(v) < 0.4) == 4.0
    assert M.settle_time(t, np.abs(v) < 2.0) == 0.0
    assert M.settle_time(t, np.abs(v) < 0.1) == 5.0
    assert M.settle_time(t, np.abs(v) < -1) is None


def test_goal_metrics_in_the_goal_frame_and_sign_changes():
    t = np.arange(0, 20001) * 1e-3
    goal = Goal(1.0, 2.0, math.pi / 2)
    # the car approaches the goal along the goal's x axis (world +y), from 1 m behind it
    e = np.exp(-t)
    x = np.full_like(t, 1.0)
    y = 2.0 - e
    theta = np.full_like(t, math.pi / 2) + 0.1 * e
    phi = 0.05 * e
    v1 = np.sin(t)  # changes sign at pi, 2 pi, 3 pi, 4 pi, 5 pi, 6 pi
    m = M.run_metrics(_arrays(t, x, y, theta, phi, v1, np.zeros_like(t)), "goal", goal, 1.0)
    assert m["initial_error"]["x"] == pytest.approx(-1.0)
    assert m["initial_error"]["y"] == pytest.approx(0.0, abs=1e-12)
    assert m["final_error"]["x"] == pytest.approx(-math.exp(-20.0), rel=1e-6)
    assert m["final_error"]["theta"] == pytest.approx(0.1 * math.exp(-20.0), rel=1e-6)
    tol = m["tolerances"][0]  # 0.05 m / 0.02 rad: position is the slowest, exp(-t) <= 0.05 at t = 3.0
    assert tol["time_to_enter"] == pytest.approx(math.log(20.0), abs=1.5e-3)
    assert m["settle_times"]["0.01"]["phi"] == pytest.approx(math.log(5.0), abs=1.5e-3)
    times = m["v1_sign_changes"]["times"]
    assert len(times) == 6
    np.testing.assert_allclose(times, math.pi * np.arange(1, 7), atol=1e-3)
    for a, b in m["v1_sign_changes"]["intervals"]:
        assert b - a <= 2e-3
    json.dumps(m, allow_nan=False)


def test_path_metrics_with_a_straight_path():
    pytest.importorskip("car_control.reference.path")
    from car_control.reference.path import SampledPath
    path = SampledPath.from_points(np.linspace(0, 10, 201), np.zeros(201))
    t = np.linspace(0, 5, 501)
    d = 0.3 * np.exp(-t)
    arrays = _arrays(t, t.copy(), d, np.zeros_like(t), np.zeros_like(t), np.ones_like(t), np.zeros_like(t))
    m = M.run_metrics(arrays, "path", path, 1.0)
    assert m["initial_distance"] == pytest.approx(0.3, abs=1e-9)
    assert m["final_distance"] == pytest.approx(0.3 * math.exp(-5), abs=1e-9)
    assert m["time_to_converge"] == pytest.approx(math.log(30.0), abs=0.011)


def test_json_safe_turns_non_finite_into_none():
    out = M.json_safe({"a": float("inf"), "b": np.float64("nan"), "c": np.arange(3), "d": (np.int64(2), True)})
    assert out == {"a": None, "b": None, "c": [0, 1, 2], "d": [2, True]}
    json.dumps(out, allow_nan=False)


def test_summary_line_for_each_kind():
    t, ref, arrays = _tracking_case()
    line = M.summary_line(M.json_safe(M.trajectory_metrics(arrays, ref)))
    assert "converged" in line and "1.96 s" in line
    assert M.summary_line({}) == "no metrics"


def test_a_path_is_measured_at_the_strategys_steered_point():
    from car_control.reference.kinds import build_reference

    # A car whose FRONT axle runs on the circle of radius 3 m around (0, 3): its rear axle is on
    # the circle of radius sqrt(R^2 - l^2) (the chord l from rear to front axle), heading tangent
    # to that inner circle.
    radius, wheelbase = 3.0, 1.0
    path = build_reference("path", "circle", {"radius": radius, "angular_velocity": 1 / radius},
                           wheelbase=wheelbase, sample_period=0.001, duration=40.0)
    inner = math.sqrt(radius * radius - wheelbase * wheelbase)
    angle = np.linspace(0.0, 2.0, 50)
    arrays = {"t": angle, "x": inner * np.sin(angle), "y": 3.0 - inner * np.cos(angle),
              "theta": angle, "phi": np.full(50, math.asin(wheelbase / radius)),
              "v1": np.ones(50), "v2": np.zeros(50)}
    # (x, y) + l (cos theta, sin theta) lies on the circle: check the construction first
    fx, fy = steered_xy(arrays["x"], arrays["y"], arrays["theta"], wheelbase, "front_axle")
    np.testing.assert_allclose(np.hypot(fx, fy - 3.0), radius, atol=1e-12)
    front, _ = M.analyse_run(arrays, "path", path, wheelbase, steered_point="front_axle")
    rear, _ = M.analyse_run(arrays, "path", path, wheelbase)
    assert front["steered_point"] == "front_axle" and rear["steered_point"] == "rear_axle"
    assert abs(front["rms_distance"]) < 1e-3
    assert abs(rear["final_distance"]) == pytest.approx(radius - inner, abs=1e-3)
