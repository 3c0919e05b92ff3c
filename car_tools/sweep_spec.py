"""Sweep files (``config/sweeps/*.yaml``) and their expansion into an ordered list of runs (pure: no ROS).

A sweep file::

    description: what the sweep asks
    set: {duration: 15.0}                # --set-style overrides applied to every run (optional)
    tasks:
      - name: circle                     # short name (a file-name word)
        scenario: fig12_dynfl_circle     # a base scenario of config/scenarios (or `inline: {...}`)
        set: {duration: 15.0}            # overrides of this task (optional)
        success: {metric: rms_after, threshold: 0.02, after: 5.0}   # optional, see below
        strategies:
          - name: dynfl                  # short name
            strategy: dynamic_feedback_linearization   # default: the base scenario's
            gains: {k_p: 125.0}          # merged over the base's gains (optional)
            scenario: other_base         # optional: this strategy's own base scenario
    nonidealities:                       # each a few named levels, each a set of --set overrides
      steering_rate_limit:
        low: {vehicle.actuators.steering_rate_limit: 3.0}
        high: {vehicle.actuators.steering_rate_limit: 1.0}
    seeds:
      count: 6                           # seeds 0 .. count-1 (or `values: [..]`)
      perturbation: {x: 0.1, y: 0.1, theta: 0.1, phi: 0.0}   # start offsets, uniform in +-, m / rad

Runs are task x strategy x condition x seed, in that order, where the conditions are ``ideal``
(no override) then every ``<nonideality>=<level>`` in file order (one non-ideality at a time).
Seed ``s`` sets ``vehicle.noise.seed = s`` and offsets the base start by a draw of
``numpy.random.default_rng(s)`` (seed 0: no offset); the draw depends on the seed only, so every
strategy of a task meets the same starts (common random numbers). A run's id is the first 12 hex
digits of the SHA-256 of its full scenario (canonical JSON), so it is stable across machines and
changes whenever anything the run depends on changes.

Success (per task, default by the reference kind): ``metric`` (``rms_after``, ``max_after`` or
``final_error``, of :func:`car_tools.compare.error_summary`, at the strategy's steered point) below
``threshold`` m; defaults: path and trajectory ``rms_after`` < 0.02 m over the last ``after`` s
(default min(10, duration / 2)); goal ``final_error`` < 0.05 m.

Every expanded scenario is checked (:func:`car_tools.scenario.parse_scenario`) before anything runs;
an error is one line naming the task, strategy, condition and seed.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from car_tools.scenario_check import apply_overrides, yaml_load
from car_tools.scenario_schema import NAME_PATTERN

SUCCESS_METRICS = ("rms_after", "max_after", "final_error")
#: Default success threshold by reference kind, m.
DEFAULT_THRESHOLDS = {"path": 0.02, "trajectory": 0.02, "goal": 0.05}
DEFAULT_METRICS = {"path": "rms_after", "trajectory": "rms_after", "goal": "final_error"}
IDEAL = "ideal"
STATE_KEYS = ("x", "y", "theta", "phi")
TOP_KEYS = ("description", "set", "tasks", "nonidealities", "seeds")
TASK_KEYS = ("name", "scenario", "inline", "set", "success", "strategies")
STRATEGY_KEYS = ("name", "strategy", "gains", "scenario", "inline", "set")


@dataclass(frozen=True)
class Success:
    """When a run counts as a success: ``metric`` < ``threshold`` m (``after``: the window, s)."""

    metric: str
    threshold: float
    after: float


@dataclass(frozen=True)
class Run:
    """One expanded run: where it comes from, and its full scenario mapping."""

    run_id: str
    task: str
    strategy: str
    strategy_name: str
    nonideality: str
    level: str
    seed: int
    varied: Mapping[str, Any]          # the --set keys of the condition -> value
    start_offset: tuple[float, float, float, float]
    success: Success
    kind: str
    scenario: Mapping[str, Any] = field(repr=False)

    @property
    def condition(self) -> str:
        return IDEAL if self.nonideality == IDEAL else f"{self.nonideality}={self.level}"

    @property
    def where(self) -> str:
        return f"task {self.task}, strategy {self.strategy}, {self.condition}, seed {self.seed}"


@dataclass(frozen=True)
class Sweep:
    description: str
    runs: list[Run]
    varied_keys: list[str]             # every key any condition sets, in file order


def _err(where: str, text: str) -> ValueError:
    return ValueError(f"sweep: {where}: {' '.join(str(text).split())}")


def _mapping(value: Any, where: str, allowed: Sequence[str] | None = None) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise _err(where, f"must be a mapping, got {type(value).__name__}")
    if allowed is not None:
        unknown = [k for k in value if k not in allowed]
        if unknown:
            raise _err(where, f"unknown key {unknown[0]!r} (known: {', '.join(allowed)})")
    return dict(value)


def _word(value: Any, where: str) -> str:
    if not isinstance(value, str) or NAME_PATTERN.fullmatch(value) is None or "=" in value:
        raise _err(where, f"name must be a short file-name word (letters, digits, _ . + -), got {value!r}")
    return value


def _set_strings(overrides: Mapping[str, Any], where: str) -> list[str]:
    out = []
    for k, v in _mapping(overrides, where).items():
        if not isinstance(k, str):
            raise _err(where, f"override key must be a dotted string, got {k!r}")
        out.append(f"{k}={_yaml_value(v)}")
    return out


def _yaml_value(v: Any) -> str:
    """``v`` as a YAML flow value (infinities as .inf, which --set reads back as a number)."""
    if isinstance(v, float) and math.isinf(v):
        return ".inf" if v > 0 else "-.inf"
    return json.dumps(v)


def _base(entry: Mapping[str, Any], where: str) -> dict[str, Any] | None:
    from car_tools.scenario import find_scenario, read_scenario_file

    if "scenario" in entry and "inline" in entry:
        raise _err(where, "give scenario or inline, not both")
    if "inline" in entry:
        return copy.deepcopy(_mapping(entry["inline"], f"{where}: inline"))
    if "scenario" in entry:
        try:
            data = read_scenario_file(find_scenario(str(entry["scenario"])))
        except ValueError as exc:
            raise _err(where, exc) from None
        return _mapping(data, f"{where}: scenario {entry['scenario']}")
    return None


def _seeds(spec: Any) -> tuple[list[int], dict[str, float]]:
    seeds = _mapping(spec, "seeds", ("count", "values", "perturbation"))
    if "values" in seeds:
        values = seeds["values"]
        if not isinstance(values, list) or not values or not all(
                isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2 ** 32 for s in values):
            raise _err("seeds", "values must be a non-empty list of integers in [0, 2^32)")
    else:
        count = seeds.get("count", 1)
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 100_000:
            raise _err("seeds", f"count must be an integer in [1, 100000], got {count!r}")
        values = list(range(count))
    if len(set(values)) != len(values):
        raise _err("seeds", "values repeat")
    pert = _mapping(seeds.get("perturbation"), "seeds: perturbation", STATE_KEYS)
    for k, v in pert.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise _err("seeds: perturbation", f"{k} must be a finite number >= 0, got {v!r}")
    return values, {k: float(pert.get(k, 0.0)) for k in STATE_KEYS}


def start_offset(seed: int, perturbation: Mapping[str, float]) -> tuple[float, float, float, float]:
    """The start offset (dx m, dy m, dtheta rad, dphi rad) of ``seed``: uniform in +-perturbation,
    from ``numpy.random.default_rng(seed)``; seed 0 is the base start."""
    import numpy as np

    if seed == 0:
        return (0.0, 0.0, 0.0, 0.0)
    u = np.random.default_rng(seed).uniform(-1.0, 1.0, size=4)
    return tuple(float(u[i] * perturbation[k]) for i, k in enumerate(STATE_KEYS))


def run_id(scenario: Mapping[str, Any]) -> str:
    """The first 12 hex digits of the SHA-256 of the scenario's canonical JSON."""
    text = json.dumps(scenario, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def _success(spec: Any, kind: str, duration: float, where: str) -> Success:
    s = _mapping(spec, f"{where}: success", ("metric", "threshold", "after"))
    metric = s.get("metric", DEFAULT_METRICS[kind])
    if metric not in SUCCESS_METRICS:
        raise _err(f"{where}: success", f"metric must be one of {', '.join(SUCCESS_METRICS)}, got {metric!r}")
    threshold = s.get("threshold", DEFAULT_THRESHOLDS[kind])
    after = s.get("after", min(10.0, duration / 2.0))
    for name, v in (("threshold", threshold), ("after", after)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise _err(f"{where}: success", f"{name} must be a finite number > 0, got {v!r}")
    return Success(str(metric), float(threshold), float(after))


def _conditions(spec: Any) -> tuple[list[tuple[str, str, list[str], dict[str, Any]]], list[str]]:
    """[(nonideality, level, --set strings, {key: value})], ideal first; and every varied key."""
    out: list[tuple[str, str, list[str], dict[str, Any]]] = [(IDEAL, IDEAL, [], {})]
    keys: list[str] = []
    for ni, levels in _mapping(spec, "nonidealities").items():
        _word(ni, f"nonidealities: {ni!r}")
        for level, overrides in _mapping(levels, f"nonidealities: {ni}").items():
            where = f"nonidealities: {ni}: level {level!r}"
            _word(str(level), where)
            values = _mapping(overrides, where)
            out.append((ni, str(level), _set_strings(values, where), values))
            keys += [k for k in values if k not in keys]
    return out, keys


def expand(spec: Any) -> Sweep:
    """All runs of a sweep mapping, in order, each scenario checked; ValueError (one line) naming where."""
    from car_tools.scenario import parse_scenario

    top = _mapping(spec, "the file", TOP_KEYS)
    common = _set_strings(top.get("set"), "set")
    seeds, pert = _seeds(top.get("seeds"))
    conditions, varied_keys = _conditions(top.get("nonidealities"))
    tasks = top.get("tasks")
    if not isinstance(tasks, list) or not tasks:
        raise _err("tasks", "must be a non-empty list")
    runs: list[Run] = []
    seen_tasks: set[str] = set()
    ids: dict[str, str] = {}
    checked: set[str] = set()
    for i, task_spec in enumerate(tasks):
        task = _mapping(task_spec, f"tasks[{i}]", TASK_KEYS)
        tname = _word(task.get("name"), f"tasks[{i}]")
        if tname in seen_tasks:
            raise _err(f"task {tname}", "the name repeats")
        seen_tasks.add(tname)
        task_base = _base(task, f"task {tname}")
        task_set = _set_strings(task.get("set"), f"task {tname}: set")
        strategies = task.get("strategies")
        if not isinstance(strategies, list) or not strategies:
            raise _err(f"task {tname}", "strategies must be a non-empty list")
        seen_strats: set[str] = set()
        for j, strat_spec in enumerate(strategies):
            strat = _mapping(strat_spec, f"task {tname}: strategies[{j}]", STRATEGY_KEYS)
            sname = _word(strat.get("name"), f"task {tname}: strategies[{j}]")
            where = f"task {tname}, strategy {sname}"
            if sname in seen_strats:
                raise _err(where, "the name repeats")
            seen_strats.add(sname)
            base = _base(strat, where)
            base = base if base is not None else copy.deepcopy(task_base)
            if base is None:
                raise _err(where, "no base scenario: give scenario or inline on the task or the strategy")
            s_set = _set_strings(strat.get("set"), f"{where}: set")
            base.setdefault("strategy", {})
            if not isinstance(base["strategy"], dict):
                raise _err(where, "the base scenario's strategy is not a mapping")
            if "strategy" in strat:
                if strat["strategy"] != base["strategy"].get("name"):
                    base["strategy"]["gains"] = {}
                base["strategy"]["name"] = strat["strategy"]
            gains = _mapping(strat.get("gains"), f"{where}: gains")
            base["strategy"]["gains"] = {**_mapping(base["strategy"].get("gains"), f"{where}: base gains"), **gains}
            try:
                base = apply_overrides(base, common + task_set + s_set)
                parsed = parse_scenario(base, default_name=f"{tname}.{sname}")
            except ValueError as exc:
                raise _err(where, exc) from None
            kind = str(getattr(parsed.reference.kind, "value", parsed.reference.kind))
            success = _success(task.get("success"), kind, parsed.duration, f"task {tname}")
            base.pop("initial_chained", None)
            for ni, level, sets, values in conditions:
                cond = IDEAL if ni == IDEAL else f"{ni}={level}"
                for seed in seeds:
                    rwhere = f"{where}, {cond}, seed {seed}"
                    off = start_offset(seed, pert)
                    q0 = [float(a + b) for a, b in zip(parsed.initial_state, off)]   # the car's 4: trailers aligned
                    data = copy.deepcopy(base)
                    data["name"] = f"{tname}.{sname}.{cond.replace('=', '.')}.s{seed}"
                    data["description"] = (f"car sweep run: task {tname}, strategy {sname} "
                                           f"({parsed.strategy.name}), {cond}, seed {seed} (start offset "
                                           f"{', '.join(f'{o:+.4g}' for o in off)}). Base: "
                                           + " ".join(str(base.get('description', '')).split()))
                    data["initial_state"] = q0
                    try:
                        data = apply_overrides(data, [*sets, f"vehicle.noise.seed={seed}"])
                        _check_run(data, checked)
                    except ValueError as exc:
                        raise _err(rwhere, exc) from None
                    data = json.loads(json.dumps(data))  # plain lists / dicts, as YAML writes them
                    rid = run_id(data)
                    if rid in ids:
                        raise _err(rwhere, f"same scenario as {ids[rid]}")
                    ids[rid] = rwhere
                    runs.append(Run(rid, tname, sname, parsed.strategy.name, ni, level, seed, values, off,
                                    success, kind, data))
    return Sweep(str(top.get("description", "")), runs, varied_keys)


def _check_run(data: Mapping[str, Any], checked: set[str]) -> None:
    """:func:`car_tools.scenario.parse_scenario`'s checks of ``data``; the reference (the costly part:
    built and bounded) only once per distinct reference, wheelbase, period and duration."""
    from car_common.bounds import DEFAULT_BOUNDS
    from car_sim.vehicle import initial_state_problem
    from car_tools.scenario import _vehicle, parse_scenario
    from car_tools.scenario_check import check_scenario_data

    clean = check_scenario_data(data)
    key = json.dumps([clean["reference"], clean["vehicle"]["wheelbase"], clean["strategy"].get("wheelbase"),
                      clean["control_period"], clean["duration"]], sort_keys=True, default=str)
    if key not in checked:
        parse_scenario(data)
        checked.add(key)
        return
    if NAME_PATTERN.fullmatch(str(clean.get("name", ""))) is None:
        raise ValueError(f"scenario: name must be a file name, got {clean.get('name')!r}")
    _vehicle(clean["vehicle"])
    problem = initial_state_problem(DEFAULT_BOUNDS, clean["initial_state"][:4])
    if problem:
        raise ValueError(f"scenario: {' '.join(str(problem).split())}")


def load_sweep(path: str | Path) -> Sweep:
    """Read and expand a sweep file; ValueError (one line) for an unreadable or invalid one."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"sweep: {path}: cannot read: {exc}") from None
    try:
        data = yaml_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"sweep: {path}: not valid YAML: {' '.join(str(exc).split())}") from None
    return expand(data)


def scenario_yaml(run: Run) -> str:
    """The run's full scenario as YAML (what ``DIR/scenarios/<run_id>.yaml`` holds)."""
    return yaml.safe_dump(dict(run.scenario), sort_keys=False, width=110)
