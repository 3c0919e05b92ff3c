"""The batch path of the path-tracking baselines pure pursuit, Stanley and LQR equals their scalar
``command()`` (step level) and the scalar headless runner (run level, the sweep's path_circle runs)."""
from __future__ import annotations

import contextlib
import dataclasses
import io
import math
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from car_common.bounds import Bounds
from car_control.reference.kinds import build_reference_from_spec
from car_control.strategies import make_strategy
from car_tools.batch_run import _state_ok, guarded_commands, run_batch
from car_tools.headless import simulate
from car_tools.scenario import load_scenario, parse_scenario
from exact_numpy import run_exact

ROOT = Path(__file__).resolve().parents[1]
LAWS = ("pure_pursuit", "stanley", "lqr")
STATE_KEYS = ("x", "y", "theta", "phi")


@lru_cache(maxsize=None)
def _sweep():
    from car_tools.sweep_spec import load_sweep
    return load_sweep(ROOT / "config" / "sweeps" / "benchmark.yaml")


def sweep_runs(law: str, conditions: tuple[str, ...], seeds: tuple[int, ...], duration: float) -> list:
    """Scenarios of the shipped sweep's path_circle runs of ``law`` (duration shortened)."""
    out = []
    for run in _sweep().runs:
        if run.task == "path_circle" and run.strategy == law and run.condition in conditions and run.seed in seeds:
            data = dict(run.scenario)
            data["duration"] = duration
            out.append(parse_scenario(data))
    assert len(out) == len(conditions) * len(seeds)
    return out


def _scalar_final(scenario) -> dict[str, float]:
    with contextlib.redirect_stderr(io.StringIO()):
        arrays, _g, _d, _s = simulate(scenario)
    return {k: float(arrays[k][-1]) for k in STATE_KEYS}


def _split(answer):
    """(v1, v2, guards) of a batch_command answer (guards {} when it returned two arrays)."""
    return (answer[0], answer[1], answer[2]) if len(answer) == 3 else (answer[0], answer[1], {})


def _circle(law: str, duration: float = 25.0, gains: dict | None = None):
    """(strategy, scalar factory, path) on the path_circle reference (closed for 25 s, open for 5 s)."""
    base = load_scenario(f"path_circle_{law}")
    merged = dict(base.strategy.gains or {}, **(gains or {}))
    return make_strategy(law, 1.0, merged), (lambda: make_strategy(law, 1.0, merged)), _path(duration)


@lru_cache(maxsize=None)
def _path(duration: float):
    """The path_circle reference (the same for the three laws) built for ``duration`` s."""
    return build_reference_from_spec(load_scenario("path_circle_stanley").reference, 1.0, 0.001, duration)


def _random_states(rng, n: int) -> np.ndarray:
    """States around the circle of radius 3 m about (0, 3): both headings, offsets up to 0.8 m."""
    a = rng.uniform(0.0, 2.0 * math.pi, n)
    r = 3.0 + rng.uniform(-0.8, 0.8, n)
    heading = a + rng.choice([0.0, math.pi], n) + rng.uniform(-0.6, 0.6, n)
    return np.column_stack([r * np.sin(a), 3.0 - r * np.cos(a), np.mod(heading + math.pi, 2 * math.pi) - math.pi,
                            rng.uniform(-0.9, 0.9, n)])


def _step_check(law: str, gains: dict | None, duration: float, extra: np.ndarray | None = None,
                expect_guards: dict[str, int] | None = None) -> None:
    """Three steps of random states moved a little each step (the hints are used): batch == scalar
    row by row (v1, v2 to 1e-12 relative, guard tokens)."""
    rng = np.random.default_rng(11)
    batch, scalar_law, path = _circle(law, duration, gains)
    states = _random_states(rng, 50)
    if extra is not None:
        states = np.vstack([states, extra])
    scalars = [scalar_law() for _ in states]
    refs = [path] * len(states)   # one list for all steps, as batch_run passes it (a new list: new runs)
    fired: dict[str, int] = {}
    for step in range(3):
        if step:
            states = states + rng.normal(0.0, 0.02, states.shape)
        v1, v2, guards = _split(batch.batch_command(0.001 * step, states, refs))
        for token, rows in guards.items():
            fired[token] = fired.get(token, 0) + int(np.sum(rows))
        for i, strategy in enumerate(scalars):
            out = strategy.command(0.001 * step, tuple(float(v) for v in states[i]), path)
            assert v1[i] == pytest.approx(out.drive_velocity, rel=1e-12, abs=1e-13), (step, i)
            assert v2[i] == pytest.approx(out.steering_rate, rel=1e-12, abs=1e-12), (step, i)
            want = set(out.guard.split())
            got = {token for token, rows in guards.items() if rows[i]}
            assert got == want, (step, i, got, want)
    for token, count in (expect_guards or {}).items():
        assert fired.get(token, 0) >= count, (token, fired)


@pytest.mark.parametrize("duration", [25.0, 5.0], ids=["closed", "open"])
@pytest.mark.parametrize("law", LAWS)
def test_step_batch_equals_command(law, duration):
    _step_check(law, None, duration)


def test_step_pure_pursuit_backwards_and_regulated_speed():
    """path_speed < 0 (carrot behind) and the Nav2 curvature-regulated speed (small radii scale v)."""
    _step_check("pure_pursuit", {"path_speed": -1.0}, 25.0)
    _step_check("pure_pursuit", {"regulate_speed": 1, "regulated_min_radius": 2.5, "regulated_min_speed": 0.3}, 25.0)
    batch, _f, path = _circle("pure_pursuit", 25.0, {"regulate_speed": 1, "regulated_min_radius": 2.5})
    v1, _v2 = batch.batch_command(0.0, _random_states(np.random.default_rng(2), 50), [path] * 50)
    assert np.any(np.abs(v1) < 1.0) and np.any(np.abs(v1) == 1.0)   # both branches of the regulation taken


def test_step_lqr_guards():
    """Rear axle at the circle's centre (1 - kappa e -> 0: curvature_centre) and a speed below
    min_speed (low_speed): the same tokens per row as the scalar law."""
    centre = np.array([[0.0, 3.0, 0.3, 0.0], [0.05, 2.98, -2.0, 0.1], [-0.1, 3.05, 1.0, -0.2]])
    _step_check("lqr", None, 25.0, extra=centre, expect_guards={"curvature_centre": 3})
    _step_check("lqr", {"speed": 0.01}, 25.0, extra=centre, expect_guards={"low_speed": 150, "curvature_centre": 3})
    _step_check("lqr", {"speed": -1.0}, 25.0)


def test_path_sequence_is_refused():
    """A PathSequence (cusps) is not handled by the batch tracker: TypeError, so batch_run falls back."""
    from car_control.reference.path import PathSequence
    for law in LAWS:
        batch, _f, path = _circle(law, 5.0)
        seq = PathSequence([path])
        with pytest.raises(TypeError):
            batch.batch_command(0.0, np.zeros((2, 4)), [seq, seq])


@pytest.mark.parametrize("law", LAWS)
def test_batch_reset_after_refused_state(law):
    """A refused state resets the scalar law's projection hint; batch_reset does the same for its row
    (without it the local search near the old hint would project on the wrong side of the circle)."""
    batch, scalar_law, path = _circle(law)
    unreset = scalar_law()   # a second batch law, never reset
    scalars = [scalar_law() for _ in range(2)]
    bounds = Bounds(workspace=10.0)
    refs = [path, path]
    sequence = [np.array([[0.0, -0.2, 0.0, 0.0], [0.0, -0.2, 0.0, 0.0]]),
                np.array([[20.0, 0.0, 0.0, 0.0], [0.0, -0.1, 0.0, 0.0]]),      # row 0 refused
                np.array([[0.1, 6.1, 3.0, 0.0], [0.1, 6.1, 3.0, 0.0]])]        # the far side of the circle
    for states in sequence:
        ok = _state_ok(bounds, states)
        v1, v2, _g = _split(batch.batch_command(0.0, states, refs))
        _w1, w2, _h = _split(unreset.batch_command(0.0, states, refs))
        batch.batch_reset(~ok)
        a, b, *_flags = guarded_commands(bounds, ok, v1, v2)
        for i, strategy in enumerate(scalars):
            out = strategy.safe_command(0.0, tuple(states[i]), path, bounds)
            assert (a[i], b[i]) == pytest.approx((out.drive_velocity, out.steering_rate), abs=1e-12)
    assert abs(w2[0] - b[0]) > 1e-3   # the reset mattered


#: Conditions of the sweep checked here (the lag and noise ones: test_batch_vehicle).
BATCH_CONDITIONS = ("ideal", "rate_limit=3", "rate_limit=1", "delay=0.02", "delay=0.1")
#: Chaotic runs: LQR with a 0.1 s delay (its servo, k_phi = 20 1/s, is unstable with it: the car spins,
#: theta ~ -130 rad in 2 s); a 1e-15 m change of the start moves the final state by 1e-2 in the SCALAR
#: runner, so numpy's last-bit tan differences do too. Equal bit for bit with EXACT_NUMPY_ENV (below).
CHAOTIC = {"lqr": ("delay=0.1",)}


@pytest.mark.parametrize("law", LAWS)
def test_sweep_runs_batch_equal_scalar(law):
    """Real sweep runs (2 seeds; ideal, rate_limit and delay at both levels), 2 s: every run in the
    batch, final x, y, theta, phi within 1e-9 of simulate()."""
    conditions = tuple(c for c in BATCH_CONDITIONS if c not in CHAOTIC.get(law, ()))
    runs = sweep_runs(law, conditions, (0, 5), 2.0)
    result = run_batch(runs)
    assert result.mode == ["batch"] * len(runs)
    for i, run in enumerate(runs):
        scalar = _scalar_final(run)
        for k in STATE_KEYS:
            assert abs(result.final[k][i] - scalar[k]) <= 1e-9, (i, k, result.final[k][i], scalar[k])


def test_sweep_runs_bitwise_with_exact_numpy_env():
    """With EXACT_NUMPY_ENV (numpy's libm-exact trigonometry) the batch equals the scalar run bit for
    bit, the chaotic LQR delay=0.1 runs included."""
    code = (
        "import sys, json\n"
        "sys.path.insert(0, %r)\n"
        "from test_batch_path_baselines import sweep_runs, _scalar_final, LAWS, STATE_KEYS\n"
        "from car_tools.batch_run import run_batch, numpy_matches_libm\n"
        "d = 0.0\n"
        "for law in LAWS:\n"
        "    runs = sweep_runs(law, ('ideal', 'rate_limit=1', 'delay=0.1'), (1, 2), 2.0)\n"
        "    r = run_batch(runs)\n"
        "    assert set(r.mode) == {'batch'}, r.mode\n"
        "    for i, run in enumerate(runs):\n"
        "        d = max([d] + [abs(r.final[k][i] - _scalar_final(run)[k]) for k in STATE_KEYS])\n"
        "print(json.dumps({'exact': numpy_matches_libm(), 'diff': d}))\n" % str(ROOT / "test"))
    got = run_exact(code, timeout=300)
    if not got["exact"]:
        pytest.skip("numpy's trigonometry differs from libm here even with EXACT_NUMPY_ENV")
    assert got["diff"] == 0.0


def test_unsupported_condition_goes_scalar_and_matches():
    """A front-drive car (not in BatchVehicle) goes to the scalar runner; the batch runs beside it are unchanged."""
    runs = sweep_runs("stanley", ("ideal", "lag=0.05"), (0,), 0.5)
    runs[1] = dataclasses.replace(runs[1], vehicle=dataclasses.replace(runs[1].vehicle, model="front_drive"))
    result = run_batch(runs)
    assert result.mode[0] == "batch" and result.mode[1].startswith("scalar")
    alone = run_batch([dataclasses.replace(runs[0])])
    for k in STATE_KEYS:
        assert result.final[k][0] == alone.final[k][0]
