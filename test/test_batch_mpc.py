"""The batch path of the linear time-varying MPC (car_control/strategies/mpc.py ``batch_command`` /
``batch_reset``, car_control/strategies/_batch_mpc.py) against the scalar ``command()``: step by step
over replan instants (with the plan held between), a failed solve (both fallbacks), a reset of some
runs, a path with a cusp, and whole sweep runs of path_circle / mpc (run_batch vs simulate)."""
from __future__ import annotations

import contextlib
import io
import math
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from car_control.reference.kinds import build_reference_from_spec
from car_control.reference.path import PathSequence
from car_control.strategies import make_strategy
from car_control.strategies._mpc_qp import QpSolution, SteeringQp
from car_tools.batch_run import run_batch
from car_tools.headless import simulate
from car_tools.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]
STATE_KEYS = ("x", "y", "theta", "phi")
DT = 0.01   # s, the sweep's control period for mpc


@lru_cache(maxsize=None)
def _sweep():
    from car_tools.sweep_spec import load_sweep
    return load_sweep(ROOT / "config" / "sweeps" / "benchmark.yaml")


@lru_cache(maxsize=None)
def _circle_path():
    return build_reference_from_spec(load_scenario("path_circle_mpc").reference, 1.0, DT, 25.0)


def _gains(**extra) -> dict:
    return dict(load_scenario("path_circle_mpc").strategy.gains or {}, **extra)


def _random_states(rng, n: int) -> np.ndarray:
    """States around the circle of radius 3 m about (0, 3): both headings, offsets up to 0.6 m."""
    a = rng.uniform(0.0, 2.0 * math.pi, n)
    r = 3.0 + rng.uniform(-0.6, 0.6, n)
    heading = a + rng.choice([0.0, math.pi], n) + rng.uniform(-0.5, 0.5, n)
    return np.column_stack([r * np.sin(a), 3.0 - r * np.cos(a), np.mod(heading + math.pi, 2 * math.pi) - math.pi,
                            rng.uniform(-0.6, 0.6, n)])


def _advance(states: np.ndarray, v1: np.ndarray, v2: np.ndarray) -> np.ndarray:
    """One Euler step of eq. (4) (the states then move as in a closed loop)."""
    x, y, th, phi = states.T
    return np.column_stack([x + DT * v1 * np.cos(th), y + DT * v1 * np.sin(th),
                            th + DT * v1 * np.tan(phi), phi + DT * v2])


def _compare(path, states: np.ndarray, steps: int, gains: dict | None = None,
             resets: dict[int, np.ndarray] | None = None) -> tuple[dict[str, int], int]:
    """``steps`` control steps of batch_command vs one scalar law per row (v1, v2 to 1e-12 relative,
    the guard tokens); ``resets`` {step: rows} resets those rows (batch_reset / reset()) before the
    step. Returns the guard rows fired per token and the number of replanning commands seen."""
    batch = make_strategy("mpc", 1.0, gains or _gains())
    scalars = [make_strategy("mpc", 1.0, gains or _gains()) for _ in states]
    refs = [path] * len(states)
    fired: dict[str, int] = {}
    replans = 0
    for k in range(steps):
        t = k * DT
        rows = (resets or {}).get(k)
        if rows is not None:
            batch.batch_reset(rows)
            for i in np.flatnonzero(rows):
                scalars[i].reset()
        v1, v2, guards = batch.batch_command(t, states, refs)
        for token, rows in guards.items():
            fired[token] = fired.get(token, 0) + int(np.sum(rows))
        for i, law in enumerate(scalars):
            out = law.command(t, tuple(float(v) for v in states[i]), path)
            replans += int(out.diagnostics["replanned"])
            assert v1[i] == pytest.approx(out.drive_velocity, rel=1e-12, abs=1e-13), (k, i)
            assert v2[i] == pytest.approx(out.steering_rate, rel=1e-12, abs=1e-12), (k, i)
            got = {token for token, rows in guards.items() if rows[i]}
            assert got == set(out.guard.split()), (k, i, got, out.guard)
        states = _advance(states, v1, v2)
    return fired, replans


@pytest.mark.parametrize("linearization", ["reference", "previous"])
def test_step_batch_equals_command_over_replan_instants(linearization):
    """12 steps of 10 ms (replans at 0, 50 and 100 ms, the plan held between) on 40 runs, 5 of them
    reset at step 7 (a cold solve next)."""
    rng = np.random.default_rng(5)
    states = _random_states(rng, 40)
    resets = {7: np.isin(np.arange(40), [0, 3, 11, 20, 39])}
    _fired, replans = _compare(_circle_path(), states, 12, _gains(linearization=linearization), resets)
    assert replans == 40 * 3   # at 0, 50, 100 ms; the reset runs at 0, 50, 70 ms (next at 120 ms)


def test_step_failed_solves_report_both_fallbacks(monkeypatch):
    """A solve fails for runs above y = 3 m at 0 ms (no plan: feedforward) and for runs with x > 0
    from 50 ms on (a plan: previous plan kept), in the batch's and the scalar's QP alike."""
    good = SteeringQp.solve
    clock = {"t": 0.0}

    def solve(self, z0, *args, **kwargs):
        fail = (clock["t"] < 0.025 and z0[1] > 3.0) or (clock["t"] > 0.025 and z0[0] > 0.0)
        if not fail:
            return good(self, z0, *args, **kwargs)
        self.reset()
        n = self.w.horizon
        return QpSolution(np.full(n, np.nan), np.full((n, 3), np.nan), "maximum iterations reached", False, 4000, 1.0)

    monkeypatch.setattr(SteeringQp, "solve", solve)
    rng = np.random.default_rng(8)
    states = _random_states(rng, 30)
    batch = make_strategy("mpc", 1.0, _gains())
    scalars = [make_strategy("mpc", 1.0, _gains()) for _ in states]
    refs = [_circle_path()] * len(states)
    fired: dict[str, int] = {}
    for k in range(8):
        clock["t"] = t = k * DT
        v1, v2, guards = batch.batch_command(t, states, refs)
        for i, law in enumerate(scalars):
            out = law.command(t, tuple(float(v) for v in states[i]), refs[i])
            assert (v1[i], v2[i]) == pytest.approx((out.drive_velocity, out.steering_rate), rel=1e-12, abs=1e-12)
            assert {tok for tok, rows in guards.items() if rows[i]} == set(out.guard.split()), (k, i)
        for token, rows in guards.items():
            fired[token] = fired.get(token, 0) + int(np.sum(rows))
        states = _advance(states, v1, v2)
    assert fired.get("mpc_fallback_feedforward", 0) > 0 and fired.get("mpc_fallback_previous_plan", 0) > 0, fired


def test_step_a_path_with_a_cusp():
    """Out along the x axis to 3 m and back: runs near the cusp switch segment (and orientation)."""
    xs = np.concatenate([np.linspace(0.0, 3.0, 61), np.linspace(2.95, 0.0, 60)])
    path = PathSequence.from_points(xs, np.zeros_like(xs))
    rng = np.random.default_rng(3)
    n = 20
    states = np.column_stack([rng.uniform(2.4, 2.95, n), rng.uniform(-0.1, 0.1, n), rng.uniform(-0.2, 0.2, n),
                              np.zeros(n)])
    _compare(path, states, 80, gains={})


def sweep_runs(conditions: tuple[str, ...], seeds: tuple[int, ...], duration: float) -> list:
    """Scenarios of the shipped sweep's path_circle / mpc runs (duration shortened)."""
    out = []
    for run in _sweep().runs:
        if run.task == "path_circle" and run.strategy == "mpc" and run.condition in conditions and run.seed in seeds:
            data = dict(run.scenario)
            data["duration"] = duration
            out.append(parse_scenario(data))
    assert len(out) == len(conditions) * len(seeds)
    return out


def test_sweep_runs_batch_equal_the_scalar_runs():
    """Real sweep runs (ideal, lag, noise, delay, rate limit; two seeds), 3 s: run_batch == simulate."""
    scenarios = sweep_runs(("ideal", "lag=0.2", "noise=5cm", "delay=0.1", "rate_limit=1"), (0, 3), 3.0)
    result = run_batch(scenarios)
    assert result.mode == ["batch"] * len(scenarios)
    for i, sc in enumerate(scenarios):
        with contextlib.redirect_stderr(io.StringIO()):
            arrays, _g, _d, _s = simulate(sc)
        for key in STATE_KEYS:
            assert result.final[key][i] == pytest.approx(float(arrays[key][-1]), rel=0.0, abs=1e-9), (i, key)


def test_step_a_plan_held_over_several_of_its_steps():
    """replan_period 0.45 s > step 0.2 s: between solves the lookup walks plan[0], plan[1], plan[2]."""
    rng = np.random.default_rng(9)
    states = _random_states(rng, 20)
    _fired, replans = _compare(_circle_path(), states, 50, _gains(replan_period=0.45))
    assert replans == 20 * 2   # at 0 and 0.45 s


def test_batch_qp_data_equals_the_scalar_data():
    """_batch_mpc.batch_qp_data == SteeringQp._data linearised about the reference, entry by entry."""
    from car_control.strategies._batch_mpc import _templates, batch_qp_data
    rng = np.random.default_rng(2)
    law = make_strategy("mpc", 1.0, _gains())
    qp, n, m = law._qp, law.gains.horizon, 7
    refs = np.cumsum(rng.normal(0.0, 0.3, (m, n + 1, 3)), axis=1)
    ref_deltas = rng.uniform(-0.7, 0.7, (m, n))
    z0 = refs[:, 0] + rng.normal(0.0, 0.1, (m, 3))
    delta_prev, tau = rng.uniform(-1.0, 1.0, m), rng.uniform(-0.1, 0.3, m)
    h = rng.choice([-1.0, 1.0], m) * qp.w.dt
    got = batch_qp_data(qp, _templates(qp), z0, delta_prev, tau, refs, ref_deltas, h)
    for i in range(m):
        want = qp._data(z0[i], float(delta_prev[i]), float(tau[i]), refs[i], ref_deltas[i], refs[i, :n],
                        ref_deltas[i].copy(), float(h[i]))
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g[i], w)
