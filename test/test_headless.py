"""The headless runner: outputs, determinism, zero-order hold, what the strategy sees."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest
import yaml

from car_control.reference.kinds import ReferenceKind
from car_control.reference.types import Goal
from car_control.strategies import register
from car_control.strategies.base import Strategy, StrategyOutput, gain
from car_tools.headless import run_headless, simulate
from car_tools.report import COLUMNS, read_trajectory_csv
from car_tools.scenario import parse_scenario


@dataclass(frozen=True)
class _RampGains:
    spin: float = gain(0.0, "constant steering angle to hold, rad", minimum=-1.0, maximum=1.0)


class RampStrategy(Strategy):
    """Test law: v1 = 1 + t (m/s), v2 = 0.3 cos(3 t) (rad/s), or a fixed steering when ``spin``.

    Records every state it is given, so tests can check what the loop hands over."""

    name = "test_ramp"
    Gains = _RampGains
    _reference_kind = ReferenceKind.GOAL

    def reset(self) -> None:
        self.seen: list[tuple[float, tuple[float, float, float, float]]] = []

    def command(self, t, state, reference):
        assert isinstance(reference, Goal)
        self.seen.append((t, state))
        if self.gains.spin:
            return StrategyOutput(2.0, 0.0, {"t": t})
        guard = "test_guard" if 0.1 <= t < 0.105 else ""
        return StrategyOutput(1.0 + t, 0.3 * math.cos(3.0 * t), {"t": t}, guard=guard)


STRATEGY = RampStrategy
register("test_ramp", __name__)


def _scenario(duration=0.5, period=0.01, initial=(0.0, 0.0, 0.0, 0.0), gains=None, name="ramp"):
    return parse_scenario({
        "name": name, "vehicle": {"wheelbase": 1.0}, "initial_state": list(initial),
        "duration": duration, "control_period": period,
        "reference": {"kind": "goal", "goal": [0.0, 0.0, 0.0]},
        "strategy": {"name": "test_ramp", "gains": gains or {}}})


def test_run_writes_the_files_with_the_right_columns(tmp_path):
    scenario = _scenario()
    result = run_headless(scenario, tmp_path / "run", figures=True)
    out = tmp_path / "run"
    for name in ("trajectory.csv", "metrics.json", "scenario.yaml", "motion.png", "states.png", "inputs.png",
                 "diagnostics.csv"):
        assert (out / name).is_file(), name
    diag = (out / "diagnostics.csv").read_text().splitlines()
    assert diag[0] == "t,t" and len(diag) == 1 + 51  # the test law reports its t every period (10 ms)
    t5 = 5 * 10_000_000 * 1e-9
    assert diag[1 + 5] == f"{t5!r},{t5!r}"
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header == "t,x,y,theta,phi,v1,v2,x_g,y_g,theta_g,phi_g,dist_g"  # a goal run's error columns after
    arrays = read_trajectory_csv(out / "trajectory.csv")
    assert arrays["t"].size == scenario.steps + 1 == 51
    np.testing.assert_array_equal(arrays["t"], np.arange(51) * 10_000_000 * 1e-9)
    for c in COLUMNS:  # full precision: the csv holds exactly the arrays
        np.testing.assert_array_equal(arrays[c], result.arrays[c])
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["kind"] == "goal" and metrics["rows"] == 51
    assert metrics["run"]["guards"]["test_guard"]["count"] == 1  # t = 0.10 only (0.11 is past 0.105)
    again = parse_scenario(yaml.safe_load((out / "scenario.yaml").read_text()))
    assert again == scenario


def test_two_runs_give_identical_csv(tmp_path):
    scenario = _scenario(duration=0.3)
    run_headless(scenario, tmp_path / "a", figures=False)
    run_headless(scenario, tmp_path / "b", figures=False)
    a = (tmp_path / "a" / "trajectory.csv").read_bytes()
    assert a == (tmp_path / "b" / "trajectory.csv").read_bytes()
    assert len(a) > 1000


def test_commands_are_held_over_the_following_period():
    # Straight line (phi = 0, theta = 0): x advances by exactly v1[k] h during period k, and phi by v2[k] h.
    h = 0.01
    arrays, *_ = simulate(_scenario(duration=0.2, period=h))
    dx = np.diff(arrays["x"])
    dphi = np.diff(arrays["phi"])
    # the row's command is the one computed from the row's state (v1 = 1 + t_k)
    np.testing.assert_allclose(arrays["v1"], 1.0 + arrays["t"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(dphi, arrays["v2"][:-1] * h, rtol=1e-9, atol=1e-15)
    # the car turns a little as phi grows, so compare x against an exact held-input integration of (4)
    from car_sim.integrate import integrate
    from car_sim.models import rear_drive
    q = (0.0, 0.0, 0.0, 0.0)
    for k in range(arrays["t"].size - 1):
        q = integrate(rear_drive, q, arrays["v1"][k], arrays["v2"][k], 1.0, h, 4)
        assert q[0] == pytest.approx(arrays["x"][k + 1], abs=1e-12)
        assert q[3] == pytest.approx(arrays["phi"][k + 1], abs=1e-15)
    assert np.all(dx > 0)


def test_strategy_sees_the_heading_through_a_quaternion_and_theta_is_unwrapped(tmp_path):
    # Fixed steering: circles of radius l / tan(0.5); after 3 s at 2 m/s theta has turned ~3.3 rad.
    scenario = _scenario(duration=3.0, period=0.01, initial=(0.0, 0.0, 3.0, 0.5), gains={"spin": 0.5})
    result = run_headless(scenario, None)
    theta = result.arrays["theta"]
    assert theta[-1] > math.pi + 1.0  # unwrapped column keeps growing
    assert np.all(np.diff(theta) > 0)
    assert result.metrics["kind"] == "goal"


def test_reference_kind_must_match_the_strategy():
    data = {"name": "bad", "initial_state": [0.0, 0.0, 0.0, 0.0], "duration": 1.0,
            "reference": {"kind": "trajectory", "curve": "line"}, "strategy": {"name": "test_ramp"}}
    with pytest.raises(ValueError, match="needs a goal reference"):
        simulate(parse_scenario(data))


def test_real_strategy_short_run(tmp_path):
    pytest.importorskip("car_control.strategies.approximate_linearization")
    scenario = parse_scenario({
        "name": "al", "vehicle": {"wheelbase": 1.0}, "initial_chained": [-0.2, 0.0, math.pi, -0.1],
        "duration": 2.0, "control_period": 0.001,
        "reference": {"kind": "trajectory", "curve": "sinusoid",
                      "params": {"amplitude": 1.0, "angular_frequency": math.pi}},
        "strategy": {"name": "approximate_linearization"}})
    result = run_headless(scenario, tmp_path / "al", figures=False)
    m = result.metrics
    assert m["kind"] == "trajectory"
    assert m["initial_error"]["cartesian"] == pytest.approx(math.hypot(0.2, 0.1), rel=1e-9)
    assert m["final_error"]["cartesian"] < 0.01
    assert result.loop_seconds > 0.0  # measured (its value is a benchmark's business: car bench)


def test_car_run_headless_cli(tmp_path, capsys):
    from car_tools import cli
    pytest.importorskip("car_control.strategies.approximate_linearization")
    out = tmp_path / "cli"
    assert cli.main(["run", "fig05_approxlin_sinusoid", "--headless", "--no-figures", "--out", str(out),
                     "--set", "duration=0.5"]) == 0
    text = capsys.readouterr().out
    assert f"outputs in {out}" in text and "max |v1|" in text
    assert (out / "trajectory.csv").is_file() and not (out / "motion.png").exists()
    assert len((out / "trajectory.csv").read_text().splitlines()) == 1 + 501


def test_the_controllers_answering_rules_run_headless_too(monkeypatch, capsys):
    """The loop answers through the controller node's CommandPolicy: a law that raises gives zero
    commands (``strategy_error``, warned once) and the run goes on, as in a ROS run."""
    import car_tools.headless as headless

    class Failing(RampStrategy):
        def command(self, t, state, reference):
            if 0.2 <= t < 0.3:
                raise RuntimeError("law exploded")
            return super().command(t, state, reference)

    monkeypatch.setattr(headless, "make_strategy", lambda name, wheelbase, gains: Failing(wheelbase, gains))
    arrays, guards, _, _ = simulate(_scenario(duration=0.5, period=0.01))
    t = arrays["t"]
    failing = (t >= 0.2) & (t < 0.3)
    assert failing.sum() == 10
    assert set(arrays["v1"][failing]) == {0.0} and set(arrays["v2"][failing]) == {0.0}
    assert np.array_equal(arrays["v1"][~failing], 1.0 + t[~failing])
    assert capsys.readouterr().err.count("law exploded") == 1
    assert guards == {"test_guard": {"count": 1, "first_time": 0.1}}
