"""The batch path equals the scalar headless runner (car_tools.batch_run, car_sim.batch_vehicle)."""
from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
from pathlib import Path

import numpy as np
import pytest

from car_common.bounds import DEFAULT_BOUNDS, Bounds
from car_common.types import DriveCommand
from car_sim.batch_vehicle import BatchVehicle, unsupported_reason
from car_sim.vehicle import ActuatorOptions, Vehicle, VehicleConfig, realistic
from car_tools.batch_run import EXACT_NUMPY_ENV, FINAL_KEYS, guarded_commands, run_batch
from car_tools.headless import simulate
from car_tools.scenario import load_scenario
from exact_numpy import run_exact

ROOT = Path(__file__).resolve().parents[1]


def _scalar_final(scenario) -> dict[str, float]:
    with contextlib.redirect_stderr(io.StringIO()):   # the policy's saturation warnings
        arrays, _g, _d, _s = simulate(scenario)
    return {k: float(arrays[k][-1]) for k in FINAL_KEYS}


def _approxlin_runs(starts, duration=1.5, vehicle=None):
    base = load_scenario("fig05_approxlin_sinusoid", [f"duration={duration!r}"])
    if vehicle is not None:
        base = dataclasses.replace(base, vehicle=vehicle)
    return [dataclasses.replace(base, initial_state=tuple(float(v) for v in s)) for s in starts]


# Well away from the chained singularity theta = pi/2 (see EXACT_NUMPY_ENV for the others).
STARTS = [(-2.0, -1.0, 1.0, 0.0), (-1.8, -0.8, 0.9, 0.1), (-2.2, -1.2, 1.1, -0.1), (-0.5, 0.2, 0.0, 0.0)]


def test_batch_equals_scalar_ideal_vehicle():
    runs = _approxlin_runs(STARTS)
    result = run_batch(runs)
    assert result.mode == ["batch"] * len(runs)
    assert result.steps == sum(r.steps for r in runs)
    for i, run in enumerate(runs):
        scalar = _scalar_final(run)
        for k in FINAL_KEYS:
            assert abs(result.final[k][i] - scalar[k]) <= 1e-9, (i, k, result.final[k][i], scalar[k])


def test_batch_equals_scalar_with_elementwise_actuators():
    """Limits, dead zones, understeer and a delay that differ per run (a non-ideal vehicle)."""
    acts = [ActuatorOptions(speed_limit=2.0, steering_rate_limit=1.5, steering_angle_limit=0.6, command_delay=0.02,
                            drive_dead_zone=0.01, steering_dead_zone=0.01, understeer_gradient=0.05),
            ActuatorOptions(command_delay=0.005, steering_angle_limit=0.8),
            ActuatorOptions(),
            ActuatorOptions(speed_limit=3.0, command_delay=0.0004)]   # rounds to 0 delay steps
    runs = [dataclasses.replace(r, vehicle=VehicleConfig(wheelbase=1.0, actuators=a))
            for r, a in zip(_approxlin_runs(STARTS), acts)]
    result = run_batch(runs)
    assert result.mode == ["batch"] * len(runs)
    for i, run in enumerate(runs):
        scalar = _scalar_final(run)
        for k in FINAL_KEYS:
            assert abs(result.final[k][i] - scalar[k]) <= 1e-9, (i, k)


def test_one_run_and_unsupported_vehicle_falls_back_to_scalar():
    runs = _approxlin_runs(STARTS[:1], duration=0.5)
    one = run_batch(runs)
    assert one.mode == ["batch"]
    front = dataclasses.replace(runs[0], vehicle=dataclasses.replace(runs[0].vehicle, model="front_drive"))
    assert unsupported_reason(front.vehicle) == "model front_drive"
    assert unsupported_reason(realistic(runs[0].vehicle)) == ""    # lag, noise, bias: batched
    mixed = run_batch([front, runs[0]])
    assert mixed.mode == ["scalar: vehicle: model front_drive", "batch"]
    scalar = _scalar_final(front)
    for k in FINAL_KEYS:
        assert mixed.final[k][0] == scalar[k]          # the scalar runner itself
        assert mixed.final[k][1] == one.final[k][0]    # batch of 2 == batch of 1


def test_refused_state_gets_zero_command_as_the_scalar_policy():
    """A car past the workspace bound: the scalar policy answers every state with a zero command,
    so the car never moves; the batch does the same, and counts each refusal."""
    bounds = Bounds(workspace=1.0)
    v1 = np.array([1.0, 60.0, math.nan, 1.0, -200.0])
    v2 = np.array([0.5, -300.0, 0.0, math.inf, 1.0])
    ok = np.array([True, True, True, True, False])
    a, b, nonfinite, over_speed, over_rate = guarded_commands(bounds, ok, v1, v2)
    assert list(a) == [1.0, 50.0, 0.0, 0.0, 0.0] and list(b) == [0.5, -100.0, 0.0, 0.0, 0.0]
    assert list(nonfinite) == [False, False, True, True, False]
    assert list(over_speed) == [False, True, False, False, False]
    assert list(over_rate) == [False, True, False, False, False]
    from car_control.reference.kinds import build_reference_from_spec
    from car_control.strategies import make_strategy
    from car_tools.batch_run import _state_ok
    states = np.array([[0.0, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.6], [math.nan, 0, 0, 0]])
    assert list(_state_ok(bounds, states)) == [True, False, False, False]
    runs = _approxlin_runs(STARTS, duration=0.2)
    strategy = make_strategy("approximate_linearization", 1.0, runs[0].strategy.gains)
    ref = build_reference_from_spec(runs[0].reference, 1.0, 0.001, 0.2)
    for s, expect in zip(states, _state_ok(bounds, states)):
        out = strategy.safe_command(0.0, tuple(s), ref, bounds)
        assert bool(out.refused) == (not expect)


def test_out_of_workspace_run_matches_scalar(monkeypatch):
    """Same scenario, a tiny workspace: the car reaches the edge; both runners stop it the same way."""
    import car_tools.headless as headless
    bounds = Bounds(workspace=2.01)
    runs = _approxlin_runs([(-2.0, -1.0, 1.0, 0.0)], duration=1.0)
    batch = run_batch(runs, bounds)
    free = run_batch(runs)
    assert abs(batch.final["x"][0] - free.final["x"][0]) > 0.1   # the edge acted
    # The scalar runner with the same bounds: its policy and vehicle take DEFAULT_BOUNDS by default.
    monkeypatch.setattr(headless, "DEFAULT_BOUNDS", bounds)
    real_vehicle = headless.Vehicle
    monkeypatch.setattr(headless, "Vehicle", lambda c, s: real_vehicle(c, s, bounds))
    scalar = _scalar_final(runs[0])
    assert max(abs(batch.final["x"][0]), abs(batch.final["y"][0])) <= 2.01
    for k in FINAL_KEYS:
        assert abs(batch.final[k][0] - scalar[k]) <= 1e-9, k


def test_batch_vehicle_step_matches_vehicle():
    """Vehicle.step against BatchVehicle.step on random held commands, incl. v2 = 0 (exact arc)."""
    rng = np.random.default_rng(3)
    configs = [VehicleConfig(), VehicleConfig(actuators=ActuatorOptions(steering_angle_limit=0.5, command_delay=0.003))]
    starts = [(0.0, 0.0, 0.3, 0.2), (1.0, -1.0, -2.0, 0.4)]
    cars = [Vehicle(c, s) for c, s in zip(configs, starts)]
    batch = BatchVehicle(configs, starts, DEFAULT_BOUNDS)
    for k in range(300):
        v1 = rng.uniform(-3, 3, 2)
        v2 = np.where(rng.random(2) < 0.3, 0.0, rng.uniform(-5, 5, 2))
        for car, a, b in zip(cars, v1, v2):
            car.step(DriveCommand(float(a), float(b)), 0.001)
        batch.step(v1, v2, 0.001)
        assert np.max(np.abs(batch.state - np.array([c.state for c in cars]))) <= 1e-12


def test_chaotic_runs_bitwise_equal_with_exact_numpy_env():
    """Starts near the chained singularity (theta ~ pi/2), saturated for most of the run: last-bit
    differences of numpy's AVX-512 tan grow to O(1); with EXACT_NUMPY_ENV the batch is bitwise equal."""
    code = (
        "import sys, json, dataclasses\n"
        "sys.path.insert(0, %r)\n"
        "from test_batch_run import _approxlin_runs, _scalar_final\n"
        "from car_tools.batch_run import run_batch, numpy_matches_libm, FINAL_KEYS\n"
        "runs = _approxlin_runs([(-1.9, -1.23, 1.50, 0.0), (-2.03, -1.02, 1.519, 0.0)], duration=1.0)\n"
        "r = run_batch(runs)\n"
        "d = max(abs(r.final[k][i] - _scalar_final(run)[k]) for i, run in enumerate(runs) for k in FINAL_KEYS)\n"
        "print(json.dumps({'exact': numpy_matches_libm(), 'diff': d}))\n" % str(ROOT / "test"))
    got = run_exact(code, timeout=300)
    if not got["exact"]:
        pytest.skip("numpy's trigonometry differs from libm here even with EXACT_NUMPY_ENV")
    assert got["diff"] == 0.0


def _rwf_runs(starts, duration=1.5, vehicle=None):
    base = load_scenario("path_circle_rear_wheel_feedback", [f"duration={duration!r}"])
    if vehicle is not None:
        base = dataclasses.replace(base, vehicle=vehicle)
    return [dataclasses.replace(base, initial_state=tuple(float(v) for v in s)) for s in starts]


RWF_STARTS = [(0.0, -0.5, 0.0, 0.0), (0.3, -0.2, 0.3, 0.1), (-3.5, 3.0, -1.4, 0.0), (0.0, 6.4, 3.1, -0.2)]


@pytest.mark.parametrize("vehicle", [None, VehicleConfig(wheelbase=1.0, actuators=ActuatorOptions(
    speed_limit=2.0, steering_rate_limit=1.5, steering_angle_limit=0.6, command_delay=0.02,
    drive_dead_zone=0.01, steering_dead_zone=0.01, understeer_gradient=0.05))], ids=["ideal", "actuators"])
def test_rear_wheel_feedback_batch_equals_scalar(vehicle):
    runs = _rwf_runs(RWF_STARTS, vehicle=vehicle)
    result = run_batch(runs)
    assert result.mode == ["batch"] * len(runs)
    for i, run in enumerate(runs):
        scalar = _scalar_final(run)
        for k in FINAL_KEYS:
            assert abs(result.final[k][i] - scalar[k]) <= 1e-9, (i, k, result.final[k][i], scalar[k])


def test_rear_wheel_feedback_batch_reset_after_refused_state():
    """A refused state resets the scalar law (its projection hint): the next state is projected over
    the whole path. The batch law with batch_reset on the refused row answers the same; without the
    reset its local search (within 1 m of the old hint) would find the wrong side of the circle."""
    from car_control.reference.kinds import build_reference_from_spec
    from car_control.strategies import make_strategy
    from car_tools.batch_run import _state_ok
    run = _rwf_runs(RWF_STARTS[:1])[0]
    path = build_reference_from_spec(run.reference, 1.0, 0.001, 25.0)   # the whole circle: closed
    assert path.closed
    bounds = Bounds(workspace=10.0)
    sequence = [np.array([[0.0, -0.2, 0.0, 0.0], [0.0, -0.2, 0.0, 0.0]]),
                np.array([[20.0, 0.0, 0.0, 0.0], [0.0, -0.1, 0.0, 0.0]]),      # row 0 refused
                np.array([[0.1, 6.1, 3.0, 0.0], [0.1, 6.1, 3.0, 0.0]])]        # the far side of the circle
    batch = make_strategy("rear_wheel_feedback", 1.0, run.strategy.gains)
    unreset = make_strategy("rear_wheel_feedback", 1.0, run.strategy.gains)
    scalars = [make_strategy("rear_wheel_feedback", 1.0, run.strategy.gains) for _ in range(2)]
    refs = [path, path]
    for states in sequence:
        ok = _state_ok(bounds, states)
        v1, v2, _guards = batch.batch_command(0.0, states, refs)
        _, w2, _ = unreset.batch_command(0.0, states, refs)
        batch.batch_reset(~ok)
        a, b, *_flags = guarded_commands(bounds, ok, v1, v2)
        for i, strategy in enumerate(scalars):
            out = strategy.safe_command(0.0, tuple(states[i]), path, bounds)
            assert (a[i], b[i]) == pytest.approx((out.drive_velocity, out.steering_rate), abs=1e-12)
    assert abs(w2[0] - b[0]) > 1e-3   # the reset mattered


@pytest.mark.parametrize("duration", [25.0, 5.0], ids=["closed", "open"])
def test_batch_path_locate_equals_sampled_path(duration):
    """BatchPath.locate against SampledPath.locate on random points, with and without hints
    (hints near the closed circle's seam s = 0 / L included; beyond an open path's ends too)."""
    from car_control.reference.batch_path import BatchPath
    from car_control.reference.kinds import build_reference_from_spec
    run = _rwf_runs(RWF_STARTS[:1])[0]
    path = build_reference_from_spec(run.reference, 1.0, 0.001, duration)
    assert path.closed == (duration > 20)
    rng = np.random.default_rng(5)
    m = 400
    x, y = rng.uniform(-4.5, 4.5, m), rng.uniform(-1.5, 7.5, m)
    hint = rng.uniform(-1.0, path.length + 1.0, m)
    hint[:50] = np.nan
    hint[50:80] = rng.uniform(-0.3, 0.3, 30)
    got = BatchPath(path).locate(x, y, hint)
    for i in range(m):
        want = path.locate(float(x[i]), float(y[i]), None if math.isnan(hint[i]) else float(hint[i]))
        assert [float(g[i]) for g in got] == pytest.approx(list(want), abs=1e-9), i


def _recorded_vs_simulate(runs) -> tuple[float, bool, list[str]]:
    """(max |batch - scalar| over every recorded array, guards all equal, guard tokens seen)."""
    result = run_batch(runs, record=True)
    assert result.mode == ["batch"] * len(runs)
    diff, same, seen = 0.0, True, set()
    for i, run in enumerate(runs):
        with contextlib.redirect_stderr(io.StringIO()):
            arrays, guards, _d, _s = simulate(run, truth=True)
        got = result.arrays[i]
        assert set(got) == set(arrays)
        for k in arrays:
            assert got[k].shape == arrays[k].shape
            diff = max(diff, float(np.max(np.abs(got[k] - arrays[k]))))
        same = same and result.guards[i] == guards
        seen |= set(guards)
    return diff, same, sorted(seen)


def test_recorded_arrays_and_guards_equal_simulate():
    """``record=True``: every run's arrays (t, x, y, theta unwrapped, phi, v1, v2) and guard counts
    equal :func:`simulate`'s on well-conditioned runs."""
    diff, same, _seen = _recorded_vs_simulate(_approxlin_runs(STARTS, duration=1.0))
    assert diff <= 1e-9 and same


def test_recorded_guard_tokens_bitwise_with_exact_numpy_env():
    """Near theta = pi/2 the law's chained_singularity guard and the input guard's saturation
    act; with EXACT_NUMPY_ENV the recorded arrays and the guard counts (token, count, first time)
    are those of :func:`simulate` exactly."""
    code = (
        "import sys, json\n"
        "sys.path.insert(0, %r)\n"
        "from test_batch_run import _approxlin_runs, _recorded_vs_simulate\n"
        "from car_tools.batch_run import numpy_matches_libm\n"
        "runs = _approxlin_runs([(-1.0, -0.5, 1.53, 0.0), (-1.9, -1.23, 1.50, 0.0), (-2.0, -1.0, 1.0, 0.0)],"
        " duration=1.0)\n"
        "diff, same, seen = _recorded_vs_simulate(runs)\n"
        "print(json.dumps({'exact': numpy_matches_libm(), 'diff': diff, 'same': same, 'seen': seen}))\n"
        % str(ROOT / "test"))
    got = run_exact(code, timeout=300)
    if not got["exact"]:
        pytest.skip("numpy's trigonometry differs from libm here even with EXACT_NUMPY_ENV")
    assert "chained_singularity" in got["seen"], got   # the runs exercise the law's guard tokens
    assert got["diff"] == 0.0 and got["same"], got


def test_input_guard_tokens_counted_per_bound():
    """A command over both bounds is two guard tokens (saturated_speed_bound, saturated_steering_rate_bound),
    as :meth:`Strategy.safe_command` reports them."""
    from car_tools.batch_run import _GuardTally

    bounds = Bounds(max_speed=1.0, max_steering_rate=1.0)
    ok = np.ones(3, dtype=bool)
    _a, _b, _nf, over_speed, over_rate = guarded_commands(bounds, ok, np.array([2.0, 0.5, -3.0]),
                                                          np.array([2.0, 0.5, 0.0]))
    tally = _GuardTally(3)
    tally.add("saturated_speed_bound", over_speed, 4)
    tally.add("saturated_steering_rate_bound", over_rate, 7)
    per_run = tally.per_run(1_000_000)
    assert per_run[0] == {"saturated_speed_bound": {"count": 1, "first_time": 0.004},
                          "saturated_steering_rate_bound": {"count": 1, "first_time": 0.007}}
    assert per_run[1] == {} and list(per_run[2]) == ["saturated_speed_bound"]


def test_the_suite_runs_with_the_exact_numpy_env():
    """conftest sets EXACT_NUMPY_ENV before numpy is imported (as the sweep's workers run), and it is
    conftest's copy of the constant."""
    from car_tools.batch_run import numpy_matches_libm

    assert all(os.environ.get(k) == v for k, v in EXACT_NUMPY_ENV.items())
    if not numpy_matches_libm():
        pytest.skip("numpy's trigonometry differs from libm here even with EXACT_NUMPY_ENV")
