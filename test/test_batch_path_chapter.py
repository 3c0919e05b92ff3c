"""The chapter's path and parking laws in the batch path equal their scalar laws.

input_scaling_path_following (58)-(59), input_scaling_path_parking (a Reeds-Shepp PathSequence with
cusps) and smooth_time_varying (73) in both tasks: step level (``batch_command`` against
``command()`` row by row, guard tokens included, with per-run trackers over a sequence of states)
and run level (``car_tools.batch_run.run_batch`` against ``simulate`` on the sweep's own runs).
"""
from __future__ import annotations

import contextlib
import io
import math
from pathlib import Path

import numpy as np
import pytest

from car_common.bounds import Bounds
from car_control.reference.kinds import build_reference_from_spec
from car_control.reference.path import PathSequence
from car_control.strategies import make_strategy
from car_tools.batch_run import FINAL_KEYS, _state_ok, run_batch
from car_tools.headless import simulate
from car_tools.scenario import load_scenario, parse_scenario
from car_tools.sweep_spec import load_sweep
from exact_numpy import run_exact

ROOT = Path(__file__).resolve().parents[1]
STATE_KEYS = ("x", "y", "theta", "phi")
# (sweep task, strategy name in the sweep, scenario)
LAWS = [("path_circle", "input_scaling_path_following", "path_circle_input_scaling_path_following"),
        ("path_circle", "smooth_time_varying", "path_circle_smooth_time_varying"),
        ("park", "smooth_time_varying", "park_smooth_time_varying"),
        ("park", "input_scaling_path_parking", "park_reeds_shepp")]
IDS = ["input_scaling", "smooth_tv_path", "smooth_tv_point", "reeds_shepp"]


def _scalar_final(scenario) -> dict[str, float]:
    with contextlib.redirect_stderr(io.StringIO()):   # the policy's saturation warnings
        arrays, _g, _d, _s = simulate(scenario)
    return {k: float(arrays[k][-1]) for k in FINAL_KEYS}


def _sweep_runs(task: str, strategy: str, duration: float, seeds=(0, 1, 2),
                conditions=("ideal", "rate_limit", "delay")) -> list:
    sweep = load_sweep(ROOT / "config" / "sweeps" / "benchmark.yaml")
    out = []
    for run in sweep.runs:
        if run.task == task and run.strategy_name == strategy and run.seed in seeds and run.nonideality in conditions:
            data = dict(run.scenario)
            data["duration"] = duration
            out.append(parse_scenario(data))
    return out


def _law(scenario_name: str):
    sc = load_scenario(scenario_name)
    reference = build_reference_from_spec(sc.reference, sc.vehicle.wheelbase, sc.control_period, sc.duration)
    return sc, reference, (lambda: make_strategy(sc.strategy.name, sc.vehicle.wheelbase, sc.strategy.gains))


def _compare(make, reference, sequence: np.ndarray, bounds: Bounds | None = None) -> tuple[set[str], set[int]]:
    """Feed ``sequence`` [K, N, 4] to one batch law and N scalar laws (refused rows reset both); assert
    equal commands and guard tokens at every step; return the guard tokens and path segments seen."""
    k_steps, n = sequence.shape[:2]
    batch, scalars = make(), [make() for _ in range(n)]
    refs = [reference] * n
    seen: set[str] = set()
    segments: set[int] = set()
    for k in range(k_steps):
        states, t = sequence[k], 0.01 * k
        ok = _state_ok(bounds, states) if bounds is not None else np.ones(n, dtype=bool)
        v1, v2, guards = batch.batch_command(t, np.where(ok[:, None], states, 0.0), refs)
        if hasattr(batch, "batch_reset"):
            batch.batch_reset(~ok)
        for i, strategy in enumerate(scalars):
            if not ok[i]:
                strategy.reset()
                continue
            out = strategy.command(t, tuple(float(v) for v in states[i]), reference)
            assert v1[i] == pytest.approx(out.drive_velocity, rel=1e-12, abs=1e-12), (k, i)
            assert v2[i] == pytest.approx(out.steering_rate, rel=1e-12, abs=1e-12), (k, i)
            tokens = set(out.guard.split())
            assert {tok for tok, rows in guards.items() if rows[i]} == tokens, (k, i, out.guard)
            seen |= tokens
            tracker = getattr(strategy, "_tracker", None)
            if tracker is not None and tracker.hint_s is not None:
                assert batch.batch_tracker().segment[i] == tracker.segment, (k, i)
                segments.add(tracker.segment)
    return seen, segments


def _scalar_states(scenario) -> np.ndarray:
    with contextlib.redirect_stderr(io.StringIO()):
        arrays, _g, _d, _s = simulate(scenario)
    return np.column_stack([arrays[k] for k in STATE_KEYS])


# --------------------------------------------------------------------------- step level
def test_input_scaling_step_level_random_states_and_guards():
    sc, circle, make = _law("path_circle_input_scaling_path_following")
    rng = np.random.default_rng(1)
    n = 50
    a = rng.uniform(0.0, 2 * math.pi, n)               # around the circle of radius 3 about (0, 3)
    r = 3.0 + rng.uniform(-0.6, 0.6, n)
    theta = a + rng.uniform(-0.6, 0.6, n)
    states = np.column_stack([r * np.sin(a), 3.0 - r * np.cos(a), theta, rng.uniform(-0.4, 0.4, n)])
    states[0] = (0.0, 3.0, 0.3, 0.0)                     # the centre of curvature: curvature_centre
    states[1] = (0.0, 2.9995, 0.0, 0.1)                  # 1 - d c inside min_margin
    states[2] = (0.0, -0.2, 0.5 * math.pi, 0.1)          # perpendicular (reorient)
    states[3] = (0.0, -0.2, 0.5 * math.pi + 0.0005, 0.0)  # |cos theta_p| below min_margin
    states[4] = (0.0, -0.2, math.pi - 0.2, 0.2)          # backwards along the path
    steps = np.stack([states + 0.02 * k * np.array([1.0, 1.0, 0.0, 0.0]) for k in range(4)])
    seen, _ = _compare(make, circle, steps)
    assert {"curvature_centre", "perpendicular"} <= seen


def test_smooth_time_varying_path_step_level():
    sc, circle, make = _law("path_circle_smooth_time_varying")
    rng = np.random.default_rng(2)
    n = 48
    a = rng.uniform(0.0, 2 * math.pi, n)
    r = 3.0 + rng.uniform(-0.5, 0.5, n)
    states = np.column_stack([r * np.sin(a), 3.0 - r * np.cos(a), a + rng.uniform(-1.0, 1.0, n),
                              rng.uniform(-0.5, 0.5, n)])
    states[0] = (0.0, 2.98, 0.0, 0.0)                    # 1 - d c below cos_margin
    states[1] = (0.0, -0.2, 0.5 * math.pi + 0.01, 0.0)   # perpendicular
    steps = np.stack([states + 0.03 * k * np.array([1.0, 0.0, 0.0, 0.0]) for k in range(3)])
    seen, _ = _compare(make, circle, steps)
    assert {"curvature_centre", "perpendicular"} <= seen


@pytest.mark.parametrize("heat", ["eta1", "eta2", "eta3", "eta4"])
def test_smooth_time_varying_point_step_level(heat):
    sc = load_scenario("park_smooth_time_varying")
    goal = build_reference_from_spec(sc.reference, 1.0, sc.control_period, sc.duration)
    gains = dict(sc.strategy.gains, heat=heat)
    rng = np.random.default_rng(3)
    n = 52
    states = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-3.1, 3.1, n),
                              rng.uniform(-0.6, 0.6, n)])
    states[0] = (0.5, 0.2, 0.5 * math.pi, 0.1)           # chained singularity
    states[1] = (0.5, 0.2, -0.5 * math.pi + 0.01, 0.0)
    states[2] = (0.0, 0.0, 0.0, 0.0)                     # at the goal (eta4 off)
    states[3] = (0.01, -0.01, 0.01, 0.0)
    steps = np.stack([states, states[::-1]])
    seen, _ = _compare(lambda: make_strategy("smooth_time_varying", 1.0, gains), goal, steps)
    assert "chained_singularity" in seen


def test_parking_follows_cusps_and_resets_like_the_scalar_law():
    """States walking along the Reeds-Shepp plan (forward, back, forward: two cusps), each row at its
    own pace, off the path by its own offset and 5 cm past each segment's end: the per-run segment
    and hint switch as the scalar tracker's; a refused row (beyond the workspace) resets its segment
    to 0 in both."""
    _sc, plan, make = _law("park_reeds_shepp")
    assert isinstance(plan, PathSequence) and len(plan.segments) == 3
    rng = np.random.default_rng(4)
    n, k_steps, overshoot = 30, 260, 0.05
    pace = 0.02 * rng.uniform(0.8, 1.2, n)
    offset = rng.normal(0.0, [0.01, 0.01, 0.05, 0.05], (n, 4))
    lengths = [seg.s[-1] - seg.s[0] + overshoot for seg in plan.segments]
    sequence = np.empty((k_steps, n, 4))
    for i in range(n):
        for k in range(k_steps):
            walked, j = pace[i] * k, 0
            while j < len(lengths) - 1 and walked > lengths[j]:
                walked, j = walked - lengths[j], j + 1
            seg = plan.segments[j]
            x, y, theta, *_ = seg.evaluate(seg.s[0] + walked)
            sequence[k, i] = (x, y, theta, 0.0)
    sequence += offset
    sequence[120:125, 0, 0] = 50.0                       # row 0 refused for 5 steps
    _seen, visited = _compare(make, plan, sequence, Bounds(workspace=10.0))
    assert visited == {0, 1, 2}   # the comparison covered both cusps


def test_batch_tracker_refuses_a_non_path():
    _sc, _circle, make = _law("path_circle_input_scaling_path_following")
    with pytest.raises(TypeError):
        make().batch_command(0.0, np.zeros((2, 4)), [object(), object()])


# --------------------------------------------------------------------------- run level
@pytest.mark.parametrize(("task", "strategy", "scenario", "duration"),
                         [(*law, d) for law, d in zip(LAWS, (3.0, 3.0, 2.0, 5.0))], ids=IDS)
def test_run_batch_equals_simulate_on_sweep_runs(task, strategy, scenario, duration):
    runs = _sweep_runs(task, strategy, duration)
    assert len(runs) == 15 and all(r.strategy.name == strategy for r in runs)
    result = run_batch(runs)
    assert result.mode == ["batch"] * len(runs)
    for i, run in enumerate(runs):
        scalar = _scalar_final(run)
        for k in STATE_KEYS:
            assert abs(result.final[k][i] - scalar[k]) <= 1e-9, (i, k, result.final[k][i], scalar[k])


def test_run_batch_bitwise_with_exact_numpy_env():
    """With EXACT_NUMPY_ENV (numpy's libm-exact trigonometry) every law's batch runs equal the scalar
    runs bit for bit, the delay = 0.1 s parking runs of smooth_time_varying included (chaotic enough
    that numpy's AVX-512 tan last-bit differences grow past 1e-9 there)."""
    code = (
        "import sys, json, contextlib, io\n"
        "sys.path.insert(0, %r)\n"
        "from test_batch_path_chapter import _sweep_runs, LAWS\n"
        "from car_tools.batch_run import run_batch, numpy_matches_libm\n"
        "from car_tools.headless import simulate\n"
        "diff, modes = 0.0, set()\n"
        "for task, strategy, _name in LAWS:\n"
        "    runs = _sweep_runs(task, strategy, 4.0, seeds=(0, 1), conditions=('ideal', 'delay'))\n"
        "    res = run_batch(runs)\n"
        "    modes |= set(res.mode)\n"
        "    for i, run in enumerate(runs):\n"
        "        with contextlib.redirect_stderr(io.StringIO()):\n"
        "            arrays = simulate(run)[0]\n"
        "        for k in ('x', 'y', 'theta', 'phi'):\n"
        "            diff = max(diff, abs(float(res.final[k][i]) - float(arrays[k][-1])))\n"
        "print(json.dumps({'exact': numpy_matches_libm(), 'diff': diff, 'modes': sorted(modes)}))\n"
    ) % str(ROOT / "test")
    got = run_exact(code, timeout=600, cwd=str(ROOT))
    assert got["modes"] == ["batch"]
    if not got["exact"]:
        pytest.skip("numpy's trigonometry differs from libm here even with EXACT_NUMPY_ENV")
    assert got["diff"] == 0.0
