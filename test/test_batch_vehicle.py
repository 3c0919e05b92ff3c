"""BatchVehicle simulates every non-ideality of the rear-drive Vehicle (car_sim.batch_vehicle,
car_sim.batch_sensing): states and readings equal to N scalar cars under the same commands."""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import math
import random
from pathlib import Path

import numpy as np
import pytest

from car_common.types import DriveCommand
from car_sim.batch_sensing import GaussStreams, quantise
from car_sim.batch_vehicle import BatchVehicle, unsupported_reason
from car_sim.sensing import quantise as scalar_quantise
from car_sim.vehicle import (
    REALISTIC_ACTUATORS,
    REALISTIC_NOISE,
    ActuatorOptions,
    NoiseOptions,
    Vehicle,
    VehicleConfig,
    realistic,
)
from car_tools.batch_run import FINAL_KEYS, run_batch
from car_tools.headless import simulate
from car_tools.scenario import parse_scenario
from car_tools.sweep_spec import load_sweep
from exact_numpy import run_exact

ROOT = Path(__file__).resolve().parents[1]
A, N_ = ActuatorOptions, NoiseOptions


def _drive(configs, steps, period, seed=0, starts=None):
    """Step N scalar cars and one BatchVehicle under the same random held commands (v2 = 0 on a
    third of the steps: the exact arc); returns the worst |state| and |reading| difference and
    whether the guard counts agree."""
    n = len(configs)
    rng = np.random.default_rng(seed)
    if starts is None:
        starts = [(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3), rng.uniform(-0.3, 0.3))
                  for _ in range(n)]
    cars = [Vehicle(c, s) for c, s in zip(configs, starts)]
    batch = BatchVehicle(configs, starts)
    worst_state = worst_read = 0.0
    for _ in range(steps):
        read = batch.measure()
        scalar = [car.measure() for car in cars]
        worst_read = max(worst_read, float(np.max(np.abs(read - [(m.x, m.y, m.theta, m.phi) for m in scalar]))))
        v1 = np.where(rng.random(n) < 0.05, 0.0, rng.uniform(-2.0, 2.0, n))
        v2 = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(-3.0, 3.0, n))
        for car, a, b in zip(cars, v1, v2):
            car.step(DriveCommand(float(a), float(b)), period)
        batch.step(v1, v2, period)
        worst_state = max(worst_state, float(np.max(np.abs(batch.state - [c.state for c in cars]))))
    guards = all(int(batch.guards[g][i]) == cars[i].guards.get(g, 0) for g in batch.guards for i in range(n))
    return worst_state, worst_read, guards


CASES = {
    "lag": [VehicleConfig(actuators=A(steering_time_constant=0.05)),
            VehicleConfig(actuators=A(steering_time_constant=0.2)),
            VehicleConfig(),
            VehicleConfig(actuators=A(steering_time_constant=0.01, steering_rate_limit=1.0,
                                      steering_angle_limit=0.5))],
    "noise": [VehicleConfig(noise=N_(position_std=0.01, heading_std=0.005, seed=0)),
              VehicleConfig(noise=N_(position_std=0.05, heading_std=0.02, seed=0)),    # same seed
              VehicleConfig(noise=N_(heading_std=0.02, seed=5)),                       # 1 draw: the cached pair
              VehicleConfig(noise=N_(position_std=0.02, seed=6)),
              VehicleConfig(noise=N_(steering_std=0.01, heading_std=0.01, seed=2**40 + 3)),
              VehicleConfig()],
    "bias_quantisation": [VehicleConfig(noise=N_(x_bias=0.005, y_bias=-0.005, heading_bias=0.002)),
                          VehicleConfig(noise=N_(steering_bias=0.002, position_resolution=0.001)),
                          VehicleConfig(noise=N_(heading_resolution=0.01, steering_resolution=0.005)),
                          VehicleConfig()],
    "backlash": [VehicleConfig(actuators=A(steering_backlash=0.005)),
                 VehicleConfig(actuators=A(steering_backlash=0.05, steering_rate_limit=1.0)),
                 VehicleConfig(actuators=A(steering_backlash=0.02, steering_time_constant=0.05)),
                 VehicleConfig(actuators=A(steering_backlash=0.02, steering_time_constant=0.2,
                                           steering_angle_limit=0.4)),
                 VehicleConfig()],
    "actuators": [VehicleConfig(actuators=A(command_delay=0.02, steering_dead_zone=0.5, drive_dead_zone=0.3)),
                  VehicleConfig(actuators=A(speed_limit=1.0, understeer_gradient=0.05, steering_angle_limit=0.6)),
                  VehicleConfig(wheelbase=0.4, actuators=A(command_delay=0.05, steering_rate_limit=2.0))],
    "combined": [realistic(VehicleConfig()),
                 realistic(VehicleConfig(wheelbase=0.5)),
                 VehicleConfig(actuators=dataclasses.replace(REALISTIC_ACTUATORS, steering_time_constant=0.2),
                               noise=dataclasses.replace(REALISTIC_NOISE, seed=4, steering_std=0.0)),
                 VehicleConfig(actuators=dataclasses.replace(REALISTIC_ACTUATORS, steering_backlash=0.0),
                               noise=N_(position_std=0.05, heading_std=0.02, seed=1)),
                 VehicleConfig(actuators=A(steering_time_constant=0.05, command_delay=0.02),
                               noise=N_(position_std=0.01, heading_std=0.005, seed=3, heading_resolution=0.001)),
                 VehicleConfig()],
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_batch_vehicle_equals_scalar_vehicles(case):
    configs = CASES[case]
    assert all(unsupported_reason(c) == "" for c in configs)
    for steps, period in ((2000, 0.01), (1500, 0.001)):
        state, read, guards = _drive(configs, steps, period, seed=len(case))
        assert state <= 1e-12 and read <= 1e-12, (case, period, state, read)
        assert guards, case


def test_noise_moves_the_reading_and_lag_the_state():
    """Guard against a comparison that cannot fail: the options do change what the batch computes."""
    starts = [(0.0, 0.0, 0.0, 0.0)] * 2
    noisy = BatchVehicle([VehicleConfig(noise=N_(position_std=0.01, seed=1)), VehicleConfig()], starts)
    read = noisy.measure()
    assert read[0, 0] != 0.0 and read[1, 0] == 0.0
    lag = BatchVehicle([VehicleConfig(actuators=A(steering_time_constant=0.2)), VehicleConfig()], starts)
    lag.step(np.ones(2), np.ones(2), 0.01)
    assert 0.0 < lag.state[0, 3] < lag.state[1, 3]
    play = BatchVehicle([VehicleConfig(actuators=A(steering_backlash=0.05)), VehicleConfig()], starts)
    play.step(np.ones(2), np.ones(2), 0.01)   # the actuator moves 0.01 rad, within the 0.025 half band
    assert play.state[0, 3] == 0.0 and play.state[1, 3] > 0.0


def test_gauss_streams_are_random_gauss():
    seeds = [0, 1, 7, 7, 123456789]
    refs = [random.Random(s) for s in seeds]
    streams = GaussStreams(seeds)
    rng = np.random.default_rng(0)
    for _ in range(20):
        counts = [int(c) for c in rng.integers(0, 6, len(seeds))]
        got = streams.draw(counts)
        for r, z, c in zip(refs, got, counts):
            assert z.tolist() == [r.gauss(0.0, 1.0) for _ in range(c)]


def test_quantise_equals_scalar_including_halves_and_signed_zero():
    res = 0.25
    values = [k * 0.125 for k in range(-9, 10)] + [-0.0, 0.0, 1e-9, -1e-9, 0.1249, -0.1251, 3.3, -7.7]
    got = quantise(np.array(values), np.full(len(values), res))
    want = [scalar_quantise(v, res) for v in values]
    assert [(g, math.copysign(1.0, g)) for g in got.tolist()] == [(w, math.copysign(1.0, w)) for w in want]
    assert quantise(np.array([-0.0, 0.3]), np.zeros(2)).tolist() == [-0.0, 0.3]


def test_only_other_models_are_unsupported():
    assert unsupported_reason(realistic(VehicleConfig())) == ""
    assert unsupported_reason(VehicleConfig(model="front_drive")) == "model front_drive"
    with pytest.raises(ValueError, match="front_drive"):
        BatchVehicle([VehicleConfig(model="front_drive")], [(0.0, 0.0, 0.0, 0.0)])


@functools.lru_cache(maxsize=1)
def _benchmark_runs():
    return load_sweep(str(ROOT / "config/sweeps/benchmark.yaml")).runs


def _sweep_runs(conditions, duration, seeds=None, strategy="approximate_linearization"):
    """``strategy``'s runs of the shipped sweep under ``conditions`` {(task, condition)}, shortened
    to ``duration`` s."""
    out = []
    for run in _benchmark_runs():
        if (run.strategy_name == strategy and (run.task, run.condition) in conditions
                and (seeds is None or run.seed in seeds)):
            data = dict(run.scenario)
            data["duration"] = duration
            out.append(parse_scenario(data))
    return out


def _worst_difference(scenarios):
    result = run_batch(scenarios)
    worst = 0.0
    for i, sc in enumerate(scenarios):
        with contextlib.redirect_stderr(io.StringIO()):
            arrays = simulate(sc)[0]
        worst = max(worst, max(abs(float(result.final[k][i]) - float(arrays[k][-1])) for k in FINAL_KEYS))
    return result.mode, worst


def test_sweep_lag_and_noise_runs_batch_equal_scalar():
    """Well-conditioned lag and noise runs of the sweep: approximate_linearization's noise runs on the
    sinusoid and the eight, rear_wheel_feedback's lag and noise runs on the path circle (every
    approximate_linearization lag run saturates and spins, amplifying numpy's last-bit tan
    differences to O(1): those are checked bitwise below)."""
    noise = {(t, c) for t in ("sinusoid", "eight") for c in ("noise=1cm", "noise=5cm")}
    path = {("path_circle", c) for c in ("lag=0.05", "lag=0.2", "noise=1cm", "noise=5cm")}
    runs = (_sweep_runs(noise, 1.5, seeds={0, 1})
            + _sweep_runs(path, 1.5, seeds={0, 1}, strategy="rear_wheel_feedback"))
    assert len(runs) == 16
    assert any(r.vehicle.actuators.steering_time_constant > 0 for r in runs)
    assert any(r.vehicle.noise.position_std > 0 for r in runs)
    mode, worst = _worst_difference(runs)
    assert mode == ["batch"] * len(runs)
    assert worst <= 1e-9, worst


def test_sweep_lag_and_noise_runs_bitwise_with_exact_numpy_env():
    """Every approximate_linearization lag / noise run of the sweep (some saturate and spin, where
    numpy's last-bit tan differences grow to O(1)) and the combined step-level case: bitwise equal
    with EXACT_NUMPY_ENV."""
    code = (
        "import sys, json\n"
        "sys.path.insert(0, %r)\n"
        "from test_batch_vehicle import _sweep_runs, _worst_difference, _drive, CASES\n"
        "from car_tools.batch_run import numpy_matches_libm\n"
        "cond = {(t, c) for t in ('circle', 'sinusoid', 'eight') for c in ('lag=0.05', 'lag=0.2', 'noise=1cm',"
        " 'noise=5cm')}\n"
        "runs = _sweep_runs(cond, 1.5)\n"
        "mode, worst = _worst_difference(runs)\n"
        "state, read, guards = _drive(CASES['combined'], 3000, 0.01, seed=1)\n"
        "print(json.dumps({'exact': numpy_matches_libm(), 'n': len(runs), 'batch': mode == ['batch'] * len(runs),"
        " 'diff': worst, 'step': max(state, read), 'guards': guards}))\n" % str(ROOT / "test"))
    got = run_exact(code, timeout=600)
    if not got["exact"]:
        pytest.skip("numpy's trigonometry differs from libm here even with EXACT_NUMPY_ENV")
    assert got["n"] == 72 and got["batch"] and got["guards"]
    assert got["diff"] == 0.0 and got["step"] == 0.0, got
