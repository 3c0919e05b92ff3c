"""Many headless runs advanced in lockstep with numpy: the batch twin of :func:`car_tools.headless.simulate`.

Runs that share a strategy (name, gains, controller wheelbase), control period, duration and RK4
substeps form a group; a group whose strategy has ``batch_command`` and whose vehicles
:class:`car_sim.batch_vehicle.BatchVehicle` supports is advanced together, one numpy step for all of
its runs per control period. Every other run goes through the scalar :func:`car_tools.headless.simulate`.

The loop is the headless one (module docstring of :mod:`car_tools.headless`): at step k, ``t = k
period_ns 1e-9`` s, the measured state with its heading through the quaternion
(:func:`car_common.frames.through_quaternion`), the command by the policy's rules, held over the
period. The rules of :class:`car_control.command_policy.CommandPolicy` around
:meth:`car_control.strategies.base.Strategy.safe_command`, vectorised:

- a state beyond the bounds (:func:`car_common.bounds.state_problem`: non-finite, outside the
  workspace, |phi| > max_steering_angle) gets a zero command (``refused``); the law's answer for
  that row is discarded and, if it keeps state per run, ``batch_reset(rows)`` forgets it, as the
  scalar policy resets the strategy;
- a trajectory is stale once ``t > end + RUN_REFERENCE_TIMEOUT_S``: zero command (``stale``);
- a non-finite command becomes a zero command (``non_finite``);
- a command beyond max_speed / max_steering_rate is clipped to it (``saturated``);
- a batch law that raises: the whole group is re-run by the scalar runner (which answers each run
  by the scalar rules), so an error never changes what a run does.

Final values are those of the scalar run's last trajectory row: the measured state at
``t = duration`` with theta unwrapped as :func:`numpy.unwrap` unwraps the whole column (done
incrementally, same operations), and the command answering it.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from car_common.bounds import DEFAULT_BOUNDS, SPEED_BOUND, STEERING_RATE_BOUND, Bounds
from car_control.reference.kinds import ReferenceKind, build_reference_from_spec
from car_control.strategies import make_strategy
from car_sim.batch_vehicle import BatchVehicle, unsupported_reason
from car_tools.headless import RUN_REFERENCE_TIMEOUT_S, simulate
from car_tools.scenario import controller_wheelbase

FINAL_KEYS = ("x", "y", "theta", "phi", "v1", "v2")
#: The columns of a recorded run besides t: :func:`car_tools.headless.simulate`'s with ``truth=True``.
RECORDED = ("x", "y", "theta", "phi", "v1", "v2", "true_x", "true_y", "true_theta", "true_phi")
#: numpy's AVX-512 tan (numpy 2.x on an AVX-512 CPU) differs from libm's ``math.tan`` in the last bit
#: for ~0.5% of arguments; sin, cos, arctan2 agree. That is the one source of difference between a
#: batch and a scalar run: below 1e-13 on a well-conditioned run, but a run near a singularity
#: (e.g. theta near pi/2 for a chained-form law, saturated for hundreds of steps) amplifies it to
#: O(1). Started with this environment (it must be set before numpy is imported, e.g. in the sweep's
#: worker processes) numpy uses its libm-exact code and the batch equals the scalar run bit for bit.
EXACT_NUMPY_ENV = {"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}


def numpy_matches_libm(samples: int = 4096) -> bool:
    """Whether numpy's sin, cos, tan, arctan2 equal :mod:`math`'s on a fixed probe (then batch runs
    equal scalar runs bit for bit; see :data:`EXACT_NUMPY_ENV`)."""
    x = np.random.default_rng(0).uniform(-4.0, 4.0, samples)
    y = x[::-1]
    pairs = ((np.sin, math.sin), (np.cos, math.cos), (np.tan, math.tan), (np.arctan, math.atan))
    if any(not np.array_equal(f(x), np.array([g(v) for v in x])) for f, g in pairs):
        return False
    return np.array_equal(np.arctan2(x, y), np.array([math.atan2(a, b) for a, b in zip(x, y)]))


@dataclass
class BatchResult:
    """What :func:`run_batch` produced, one entry per scenario in the order given."""

    final: dict[str, np.ndarray]          # final_<key> of FINAL_KEYS, arrays [N]
    mode: list[str]                       # "batch" or "scalar: <why>" per run
    counts: dict[str, np.ndarray] = field(default_factory=dict)   # refused, stale, non_finite, saturated [N]
    steps: int = 0                        # control periods stepped over all runs
    loop_seconds: float = 0.0             # wall time of all closed loops, s
    #: with ``record=True``: per run, the arrays of :func:`car_tools.headless.simulate` with ``truth``
    #: (t s, measured x m, y m, theta rad unwrapped, phi rad, v1 m/s, v2 rad/s, true_x ... true_phi)
    #: and its guards ({token: {count, first_time s}})
    arrays: list[dict[str, np.ndarray]] | None = None
    guards: list[dict[str, dict[str, float]]] | None = None


def batch_reason(scenario: Any, strategy: Any = None) -> str:
    """'' when ``scenario`` can run in a batch, else why it goes to the scalar runner (a car towing
    trailers always: :class:`car_sim.batch_vehicle.BatchVehicle` integrates the car alone)."""
    trailers = tuple(getattr(scenario.vehicle, "trailers", ()))
    if trailers:
        return f"vehicle: tows {len(trailers)} trailer(s) (the batch vehicle has no trailers)"
    strategy = strategy or make_strategy(scenario.strategy.name, controller_wheelbase(scenario),
                                         scenario.strategy.gains)
    if not callable(getattr(strategy, "batch_command", None)):
        return f"{scenario.strategy.name} has no batch_command"
    why = unsupported_reason(scenario.vehicle)
    return f"vehicle: {why}" if why else ""


def group_key(scenario: Any) -> tuple:
    """Runs with equal keys (strategy, gains, controller wheelbase, period, steps, substeps) share one batch."""
    return (scenario.strategy.name, repr(sorted((scenario.strategy.gains or {}).items())),
            controller_wheelbase(scenario), scenario.control_period_ns, scenario.steps, scenario.vehicle.substeps)


def run_batch(scenarios: Sequence[Any], bounds: Bounds = DEFAULT_BOUNDS, record: bool = False) -> BatchResult:
    """Run every scenario headless, batch where it can, and return their final values (and, with
    ``record``, every run's arrays and guard counts as :func:`car_tools.headless.simulate` returns them)."""
    n = len(scenarios)
    final = {k: np.zeros(n) for k in FINAL_KEYS}
    counts = {k: np.zeros(n, dtype=np.int64) for k in ("refused", "stale", "non_finite", "saturated")}
    mode = [""] * n
    arrays: list[Any] = [None] * n
    guards: list[Any] = [None] * n
    groups: dict[tuple, list[int]] = {}
    scalar: list[int] = []
    for i, sc in enumerate(scenarios):
        why = batch_reason(sc)
        if why:
            mode[i] = f"scalar: {why}"
            scalar.append(i)
        else:
            groups.setdefault(group_key(sc), []).append(i)
    steps = 0
    start = time.perf_counter()
    references: dict[tuple, Any] = {}
    for idx in groups.values():
        group = [scenarios[i] for i in idx]
        try:
            out, got, recorded = _run_group(group, bounds, references, record)
        except Exception as exc:  # noqa: BLE001 - the scalar runner answers by the scalar rules
            for i in idx:
                mode[i] = f"scalar: batch law raised {type(exc).__name__}"
            scalar.extend(idx)
            continue
        for k in FINAL_KEYS:
            final[k][idx] = out[k]
        for k in counts:
            counts[k][idx] = got[k]
        for j, i in enumerate(idx):
            mode[i] = "batch"
            if record:
                arrays[i], guards[i] = recorded[0][j], recorded[1][j]
        steps += len(idx) * group[0].steps
    for i in scalar:
        got_arrays, got_guards, _last, _secs = simulate(scenarios[i], truth=record)
        for k in FINAL_KEYS:
            final[k][i] = got_arrays[k][-1]
        if record:
            arrays[i], guards[i] = got_arrays, got_guards
        steps += scenarios[i].steps
    return BatchResult(final, mode, counts, steps, time.perf_counter() - start,
                       arrays if record else None, guards if record else None)


def _through_quaternion(yaw: np.ndarray) -> np.ndarray:
    """:func:`car_common.frames.through_quaternion`, elementwise (same operations)."""
    z, w = np.sin(0.5 * yaw), np.cos(0.5 * yaw)
    return np.arctan2(2.0 * (w * z + 0.0 * 0.0), 1.0 - 2.0 * (0.0 * 0.0 + z * z))


def _state_ok(bounds: Bounds, s: np.ndarray) -> np.ndarray:
    """Rows of ``s`` [N, 4] that :func:`car_common.bounds.state_problem` accepts."""
    finite = np.all(np.isfinite(s), axis=1)
    with np.errstate(invalid="ignore"):
        inside = (np.abs(s[:, 0]) <= bounds.workspace) & (np.abs(s[:, 1]) <= bounds.workspace)
        steer = np.abs(s[:, 3]) <= bounds.max_steering_angle
    return finite & inside & steer


def guarded_commands(bounds: Bounds, ok: np.ndarray, v1: np.ndarray, v2: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The input guard of :meth:`Strategy.safe_command` elementwise:
    ``(v1, v2, non_finite, speed_saturated, rate_saturated)``.

    Rows not ``ok`` (refused states) and non-finite commands become zero commands; the rest are
    clipped to ``max_speed`` and ``max_steering_rate`` (:func:`car_common.bounds.saturate_command`).
    """
    finite = np.isfinite(v1) & np.isfinite(v2)
    use = ok & finite
    a = np.where(use, v1, 0.0)
    b = np.where(use, v2, 0.0)
    over_speed = use & (np.abs(a) > bounds.max_speed)
    over_rate = use & (np.abs(b) > bounds.max_steering_rate)
    a = np.where(np.abs(a) > bounds.max_speed, np.copysign(bounds.max_speed, a), a)
    b = np.where(np.abs(b) > bounds.max_steering_rate, np.copysign(bounds.max_steering_rate, b), b)
    return a, b, ok & ~finite, over_speed, over_rate


class _GuardTally:
    """The policy's guard counts (:meth:`CommandPolicy._count_guards`) per run: count and first step."""

    def __init__(self, n: int):
        self.n = n
        self.count: dict[str, np.ndarray] = {}
        self.first: dict[str, np.ndarray] = {}

    def add(self, token: str, mask: np.ndarray, k: int) -> None:
        if not mask.any():
            return
        if token not in self.count:
            self.count[token] = np.zeros(self.n, dtype=np.int64)
            self.first[token] = np.full(self.n, -1, dtype=np.int64)
        self.count[token] += mask
        first = self.first[token]
        first[mask & (first < 0)] = k

    def per_run(self, period_ns: int) -> list[dict[str, dict[str, float]]]:
        """``simulate``'s guards: {token: {"count", "first_time" s}} per run (tokens in first-report order)."""
        out: list[dict[str, dict[str, float]]] = []
        for i in range(self.n):
            seen = [(int(self.first[g][i]), g) for g in self.count if self.count[g][i]]
            out.append({g: {"count": int(self.count[g][i]), "first_time": k * period_ns * 1e-9}
                        for k, g in sorted(seen)})
        return out


def _run_group(group: list[Any], bounds: Bounds, references: dict[tuple, Any], record: bool = False
               ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], Any]:
    first = group[0]
    wheelbase = controller_wheelbase(first)
    strategy = make_strategy(first.strategy.name, wheelbase, first.strategy.gains)
    kind = ReferenceKind(getattr(strategy.reference_kind, "value", strategy.reference_kind))
    refs = []
    for sc in group:
        if sc.reference.kind != kind.value:
            raise ValueError(f"strategy {sc.strategy.name} needs a {kind.value} reference")
        key = (repr(sc.reference), wheelbase, sc.control_period, sc.duration)
        if key not in references:
            references[key] = build_reference_from_spec(sc.reference, wheelbase, sc.control_period, sc.duration)
        refs.append(references[key])
    n = len(group)
    if kind is ReferenceKind.TRAJECTORY:
        stale_after = np.array([r.end_time_ns * 1e-9 + RUN_REFERENCE_TIMEOUT_S for r in refs])
    else:
        stale_after = np.full(n, math.inf)
    vehicle = BatchVehicle([sc.vehicle for sc in group], [sc.initial_state for sc in group], bounds)
    steps, period, period_ns = first.steps, first.control_period, first.control_period_ns
    got = {k: np.zeros(n, dtype=np.int64) for k in ("refused", "stale", "non_finite", "saturated")}
    tally = _GuardTally(n)
    columns = {c: np.empty((steps + 1, n)) for c in RECORDED} if record else {}
    prev = np.zeros(n)
    correction = np.zeros(n)
    law = strategy.batch_command
    reset = getattr(strategy, "batch_reset", None)
    for k in range(steps + 1):
        t = k * period_ns * 1e-9
        if record:
            true_state = vehicle.state
        measured = vehicle.measure()
        theta = _through_quaternion(measured[:, 2])
        measured[:, 2] = theta
        if k:   # np.unwrap, one sample at a time
            dd = theta - prev
            ddmod = np.mod(dd + math.pi, 2 * math.pi) - math.pi
            ddmod = np.where((ddmod == -math.pi) & (dd > 0), math.pi, ddmod)
            fix = np.where(np.abs(dd) < math.pi, 0.0, ddmod - dd)
            correction = correction + fix
        prev = theta
        ok = _state_ok(bounds, measured)
        fresh = ok & ~(t > stale_after)
        got["refused"] += ~ok
        got["stale"] += ok & ~fresh
        with np.errstate(all="ignore"):
            answer = law(t, np.where(fresh[:, None], measured, 0.0), refs)
        if reset is not None and not ok.all():
            reset(~ok)   # the scalar policy resets the law on a refused state
        law_guards = answer[2] if len(answer) > 2 else {}
        for token, mask in law_guards.items():
            tally.add(token, fresh & np.asarray(mask, dtype=bool), k)
        v1, v2, nonfinite, over_speed, over_rate = guarded_commands(
            bounds, fresh, np.asarray(answer[0], dtype=float), np.asarray(answer[1], dtype=float))
        tally.add("non_finite_command", nonfinite, k)
        tally.add("saturated_" + SPEED_BOUND, over_speed, k)
        tally.add("saturated_" + STEERING_RATE_BOUND, over_rate, k)
        got["non_finite"] += nonfinite
        got["saturated"] += over_speed | over_rate
        if record:
            for c, values in zip(RECORDED, (measured[:, 0], measured[:, 1], theta, measured[:, 3], v1, v2,
                                            true_state[:, 0], true_state[:, 1], true_state[:, 2], true_state[:, 3])):
                columns[c][k] = values
        if k < steps:
            vehicle.step(v1, v2, period)
    out = {"x": measured[:, 0], "y": measured[:, 1], "theta": theta + correction, "phi": measured[:, 3],
           "v1": v1, "v2": v2}
    recorded = None
    if record:
        t_column = np.array([k * period_ns * 1e-9 for k in range(steps + 1)])
        for c in ("theta", "true_theta"):
            columns[c] = np.unwrap(columns[c], axis=0)
        per_run = [{"t": t_column, **{c: columns[c][:, i].copy() for c in RECORDED}} for i in range(n)]
        recorded = (per_run, tally.per_run(period_ns))
    return out, got, recorded
