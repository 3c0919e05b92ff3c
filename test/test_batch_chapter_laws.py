"""Batch paths of the chapter laws equal their scalar laws: dynamic and static feedback
linearisation (trajectory tracking) and the nonsmooth time-varying law (parking).

Step level: ``batch_command`` on random states [N] (some tripping each guard) against one scalar
law per row, over a sequence of times (the stateful laws carry their state along), v1, v2 to 1e-12
relative and the guard tokens row by row. Run level: :func:`car_tools.batch_run.run_batch` against
:func:`car_tools.headless.simulate` on the shipped sweep's runs of each law (several seeds, the
rate_limit and delay conditions), final state to 1e-9; the unstable runs (delay 0.1 s) only with
:data:`car_tools.batch_run.EXACT_NUMPY_ENV` (bit for bit), where numpy's AVX-512 tan's last-bit
differences are not amplified.
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import math
from pathlib import Path

import numpy as np
import pytest

from car_control.reference.kinds import build_reference_from_spec
from car_control.strategies import make_strategy
from car_tools.batch_run import run_batch
from car_tools.headless import simulate
from car_tools.scenario import controller_wheelbase, load_scenario, parse_scenario
from car_tools.sweep_spec import load_sweep
from exact_numpy import run_exact

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "config" / "sweeps" / "benchmark.yaml"
DYNFL, STATICFL, NONSMOOTH = ("dynamic_feedback_linearization", "static_feedback_linearization",
                              "nonsmooth_time_varying")


def _close(a: float, b: float) -> bool:
    if not (math.isfinite(a) and math.isfinite(b)):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return abs(a - b) <= 1e-12 * max(1.0, abs(a))


def _step_compare(scenario: str, name: str, gains: dict | None, times, states_at, reset_at=None) -> set[str]:
    """Batch vs one scalar law per row at each time; returns the guard tokens seen."""
    sc = load_scenario(scenario)
    wheelbase = controller_wheelbase(sc)
    gains = sc.strategy.gains if gains is None else gains
    reference = build_reference_from_spec(sc.reference, wheelbase, sc.control_period, sc.duration)
    batch = make_strategy(name, wheelbase, gains)
    seen: set[str] = set()
    scalars = None
    for step, t in enumerate(times):
        states = states_at(reference, t)
        n = len(states)
        scalars = scalars or [make_strategy(name, wheelbase, gains) for _ in range(n)]
        if reset_at is not None and step == reset_at:
            rows = np.arange(n) % 3 == 0
            batch.batch_reset(rows)
            for i in np.flatnonzero(rows):
                scalars[i].reset()
        with np.errstate(all="ignore"):
            v1, v2, guards = batch.batch_command(t, states, [reference] * n)
        for i in range(n):
            with np.errstate(all="ignore"):
                out = scalars[i].command(t, tuple(float(v) for v in states[i]), reference)
            assert _close(out.drive_velocity, float(v1[i])), (t, i, out.drive_velocity, v1[i])
            assert _close(out.steering_rate, float(v2[i])), (t, i, out.steering_rate, v2[i])
            tokens = set(out.guard.split())
            assert tokens == {k for k, m in guards.items() if m[i]}, (t, i, tokens)
            seen |= tokens
    return seen


def _around_trajectory(seed: int, n: int = 48):
    rng = np.random.default_rng(seed)

    def states_at(reference, t):
        s = reference.sample(t)
        base = np.array([s.x, s.y, math.atan2(s.dy, s.dx), 0.0])
        states = base + rng.uniform(-0.3, 0.3, (n, 4)) * np.array([1.0, 1.0, 1.0, 0.5])
        states[0, 3] = 1.6                                  # steering_singularity
        states[1, 3] = -1.58
        states[2, 2] = 0.5 * math.pi - 1e-3                 # chained_singularity (chained forms)
        states[3, 2] = -0.5 * math.pi + 0.01
        states[4, :2] = base[:2] + 1e150                    # compensator / command non-finite
        return states
    return states_at


# times: the first call, steps of 1 ms, a jump, and a call before the previous one (re-initialises)
TIMES = (0.0, 0.001, 0.002, 0.5, 0.501, 0.3, 0.301, 2.0)


@pytest.mark.parametrize("scenario,gains,expected", [
    ("fig12_dynfl_circle", None, {"steering_singularity", "compensator_non_finite"}),
    ("fig16_dynfl_eight", None, {"steering_singularity", "compensator_non_finite"}),
    ("fig05_approxlin_sinusoid", {}, {"steering_singularity", "chained_singularity"}),
    ("fig12_dynfl_circle", {"form": "car", "xi_init": "xi0", "xi0": [0.01, 0.0], "xi1_reset": "reference"},
     {"xi1_reset", "steering_singularity"}),
    ("fig05_approxlin_sinusoid", {"xi_init": "xi0", "xi0": [-0.01, 0.0]}, {"xi1_reset", "chained_singularity"}),
    ("fig05_approxlin_sinusoid", {"form": "car", "xi_init": "xi0", "xi0": [0.0, 0.0]}, {"xi1_reset"}),
])
def test_dynamic_feedback_linearization_step(scenario, gains, expected):
    seen = _step_compare(scenario, DYNFL, gains, TIMES, _around_trajectory(1), reset_at=4)
    assert expected <= seen, seen


@pytest.mark.parametrize("scenario", ["fig12_dynfl_circle", "fig05_approxlin_sinusoid", "fig16_dynfl_eight"])
def test_static_feedback_linearization_step(scenario):
    seen = _step_compare(scenario, STATICFL, {}, TIMES, _around_trajectory(2))
    assert "steering_singularity" in seen


def test_nonsmooth_time_varying_step():
    """Times on both sides of the sampling instants t = h 2 pi; states at the goal give k = 0."""
    rng = np.random.default_rng(3)
    n = 48

    def states_at(goal, t):
        states = np.column_stack([goal.x + rng.uniform(-2, 2, n), goal.y + rng.uniform(-2, 2, n),
                                  goal.theta + rng.uniform(-1, 1, n), rng.uniform(-0.5, 0.5, n)])
        states[0] = (goal.x, goal.y, goal.theta, 0.0)                         # k_zero when sampled
        states[1, 2] = goal.theta + 0.5 * math.pi                             # chained_singularity
        states[2, 2] = goal.theta - 0.5 * math.pi + 0.01
        return states

    period = 2.0 * math.pi
    times = (0.0, 0.002, 1.0, period - 0.002, period, period + 0.002, 2 * period - 1e-12, 2 * period + 0.5)
    seen = _step_compare("park_nonsmooth_time_varying", NONSMOOTH, None, times, states_at, reset_at=3)
    assert {"k_zero", "chained_singularity"} <= seen, seen


def test_general_form_raises_and_runs_scalar():
    law = make_strategy(DYNFL, 0.1, {"form": "general"})
    with pytest.raises(NotImplementedError):
        law.batch_command(0.0, np.zeros((2, 4)), [None, None])
    base = load_scenario("fig12_dynfl_circle", ["duration=0.2"])
    run = dataclasses.replace(base, strategy=dataclasses.replace(base.strategy, gains={"form": "general"}))
    result = run_batch([run, run])
    assert all(m.startswith("scalar: batch law raised NotImplementedError") for m in result.mode), result.mode


# -- run level: the shipped sweep's runs ------------------------------------------------------------
RUN_CASES = [("circle", DYNFL), ("sinusoid", DYNFL), ("eight", STATICFL), ("park", NONSMOOTH)]
#: (condition, seed): the ideal car, both rate limits, the short delay (stable closed loops)
PICKS = [("ideal", 0), ("rate_limit=1", 1), ("rate_limit=3", 2), ("delay=0.02", 4)]


@functools.lru_cache(maxsize=1)
def _sweep():
    return load_sweep(SWEEP)


def sweep_runs(task: str, strategy: str, picks, duration: float) -> list:
    """The sweep's scenarios of ``strategy`` on ``task`` for the (condition, seed) ``picks``, shortened."""
    runs = [r for r in _sweep().runs if r.task == task and r.strategy_name == strategy
            and (r.condition, r.seed) in picks]
    assert len(runs) == len(picks)
    return [dataclasses.replace(parse_scenario(dict(r.scenario)), duration=duration) for r in runs]


def final_differences(scenarios) -> tuple[list[str], float, bool]:
    """(modes, max |batch - scalar| of final x, y, theta, phi, guard counts all equal)."""
    result = run_batch(scenarios, record=True)
    worst, same = 0.0, True
    for i, sc in enumerate(scenarios):
        with contextlib.redirect_stderr(io.StringIO()):
            arrays, guards, _d, _s = simulate(sc)
        for k in ("x", "y", "theta", "phi"):
            d = abs(float(result.final[k][i]) - float(arrays[k][-1]))
            worst = max(worst, d if math.isfinite(d) else math.inf)
        same = same and result.guards[i] == guards
    return result.mode, worst, same


@pytest.mark.parametrize("task,strategy", RUN_CASES)
def test_sweep_runs_batch_equal_scalar(task, strategy):
    mode, worst, same = final_differences(sweep_runs(task, strategy, PICKS, 2.0))
    assert mode == ["batch"] * len(PICKS), mode
    assert worst <= 1e-9, worst
    assert same


def test_sweep_runs_bitwise_with_exact_numpy_env():
    """Every law, including the long delay (0.1 s: unstable loops that amplify numpy's last-bit tan
    differences to O(1)): bit for bit with EXACT_NUMPY_ENV."""
    code = (
        "import json, sys\n"
        f"sys.path.insert(0, {str(ROOT / 'test')!r})\n"
        "from test_batch_chapter_laws import RUN_CASES, final_differences, sweep_runs\n"
        "from car_tools.batch_run import numpy_matches_libm\n"
        "picks = [('delay=0.1', 1), ('rate_limit=3', 3)]\n"
        "out = [final_differences(sweep_runs(t, s, picks, 2.0)) for t, s in RUN_CASES]\n"
        "print(json.dumps({'libm': numpy_matches_libm(), 'out': out}))\n")
    got = run_exact(code, timeout=300)
    if not got["libm"]:
        pytest.skip("numpy's trigonometry differs from libm here even with EXACT_NUMPY_ENV")
    for mode, worst, same in got["out"]:
        assert mode == ["batch"] * 2, mode
        assert worst == 0.0 and same, (worst, same)
