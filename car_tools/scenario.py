"""Scenario files: what one run is (vehicle, start, reference, strategy, durations, rates).

A scenario is a YAML file in ``config/scenarios/``::

    name: fig05_approxlin_sinusoid
    description: Figs. 5-7, approximate linearisation tracking a sinusoid
    vehicle: {model: rear_drive, wheelbase: 1.0, substeps: 4, profile: ideal}  # or realistic
    initial_state: [x, y, theta, phi]          # or initial_chained: [x1, x2, x3, x4]
    duration: 10.0                              # s
    control_period: 0.001                       # s
    reference:
      kind: trajectory                          # trajectory | path | goal
      curve: sinusoid                           # line | circle | sinusoid | eight | cusp
      params: {amplitude: 1.0, angular_frequency: 3.141592653589793}
      start_time: 0.0                           # s (trajectory only)
      direction: forward                        # forward | backward
      # goal: [x, y, theta]                     # kind: goal
    strategy:
      name: approximate_linearization
      gains: {lambda1: 5.0}

``--set key=value`` overrides any entry by its dotted key (``strategy.gains.lambda1=3``).
"""
from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from car_control.chained import from_chained
from car_sim.vehicle import ActuatorOptions, NoiseOptions, VehicleConfig, realistic

PACKAGE = "car_like_robot"
REFERENCE_KINDS = ("trajectory", "path", "goal")


def scenario_dirs() -> list[Path]:
    """Where scenario files are looked up: the source tree, then the installed share folder."""
    dirs = [Path(__file__).resolve().parent.parent / "config" / "scenarios"]
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory(PACKAGE)) / "config" / "scenarios")
    except Exception:  # noqa: BLE001 - no ament index: source tree only
        pass
    return [d for d in dirs if d.is_dir()]


def scenario_names() -> list[str]:
    names: set[str] = set()
    for d in scenario_dirs():
        names.update(p.stem for p in d.glob("*.yaml"))
    return sorted(names)


def find_scenario(name_or_path: str) -> Path:
    """The file of a scenario given by name (``fig05_approxlin_sinusoid``) or path."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p
    for d in scenario_dirs():
        candidate = d / f"{name_or_path}.yaml"
        if candidate.is_file():
            return candidate
    raise ValueError(f"unknown scenario {name_or_path!r}; known scenarios: {', '.join(scenario_names())}")


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """A copy of ``data`` with each ``key.sub=value`` applied (value parsed as YAML)."""
    data = copy.deepcopy(data)
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"--set takes key=value, got {item!r}")
        key, raw = item.split("=", 1)
        node = data
        parts = key.strip().split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"--set {key}: {part!r} is not a mapping in the scenario")
        node[parts[-1]] = yaml.safe_load(raw)
    return data


@dataclass(frozen=True)
class ReferenceSpec:
    kind: str
    curve: str = ""
    params: Mapping[str, Any] = field(default_factory=dict)
    start_time: float = 0.0
    direction: str = "forward"
    goal: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class StrategySpec:
    name: str
    gains: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    vehicle: VehicleConfig
    initial_state: tuple[float, float, float, float]
    duration: float
    control_period: float
    reference: ReferenceSpec
    strategy: StrategySpec
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False)

    @property
    def steps(self) -> int:
        """Number of control periods in the run."""
        return int(round(self.duration / self.control_period))

    @property
    def control_period_ns(self) -> int:
        return int(round(self.control_period * 1e9))


def _number(data: Mapping[str, Any], key: str, default: Any, valid: str, ok) -> float:
    value = data.get(key, default)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"scenario: {key} must be {valid}, got {value!r}") from None
    if not ok(number):
        raise ValueError(f"scenario: {key} must be {valid}, got {value!r}")
    return number


def _vehicle(data: Mapping[str, Any]) -> VehicleConfig:
    v = dict(data or {})
    profile = v.pop("profile", "ideal")
    act = dict(v.pop("actuators", {}) or {})
    noise = dict(v.pop("noise", {}) or {})
    config = VehicleConfig(**{k: v[k] for k in ("wheelbase", "model", "wheel_radius", "substeps") if k in v})
    unknown = set(v) - {"wheelbase", "model", "wheel_radius", "substeps"}
    if unknown:
        raise ValueError(f"scenario: unknown vehicle key(s) {sorted(unknown)}")
    if profile == "realistic":
        config = realistic(config)
    elif profile != "ideal":
        raise ValueError(f"scenario: vehicle.profile must be ideal or realistic, got {profile!r}")
    try:
        actuators = ActuatorOptions(**{**config.actuators.__dict__, **{k: float(x) for k, x in act.items()}})
        noise_opts = NoiseOptions(**{**config.noise.__dict__, **noise})
    except TypeError as exc:
        raise ValueError(f"scenario: vehicle actuators/noise: {exc}") from None
    config = VehicleConfig(config.wheelbase, config.model, config.wheel_radius, config.substeps, actuators, noise_opts)
    config.validate()
    return config


def parse_scenario(data: Mapping[str, Any], default_name: str = "scenario") -> Scenario:
    """Validate a scenario mapping; errors name the key and its valid range."""
    vehicle = _vehicle(data.get("vehicle", {}))
    if "initial_chained" in data:
        values = [float(v) for v in data["initial_chained"]]
        if len(values) != 4:
            raise ValueError("scenario: initial_chained must be [x1, x2, x3, x4]")
        initial = from_chained(*values, vehicle.wheelbase)
    else:
        initial = tuple(float(v) for v in data.get("initial_state", (0.0, 0.0, 0.0, 0.0)))
    if len(initial) != 4 or not all(math.isfinite(v) for v in initial):
        raise ValueError(f"scenario: initial_state must be 4 finite numbers [x, y, theta, phi], got {initial!r}")
    duration = _number(data, "duration", 10.0, "> 0 s", lambda x: math.isfinite(x) and x > 0)
    period = _number(data, "control_period", 0.001, "in [1e-5, 1] s", lambda x: 1e-5 <= x <= 1)
    ref = dict(data.get("reference", {"kind": "goal"}))
    kind = ref.get("kind")
    if kind not in REFERENCE_KINDS:
        raise ValueError(f"scenario: reference.kind must be one of {', '.join(REFERENCE_KINDS)}, got {kind!r}")
    goal = tuple(float(v) for v in ref.get("goal", (0.0, 0.0, 0.0)))
    if len(goal) != 3 or not all(math.isfinite(v) for v in goal):
        raise ValueError(f"scenario: reference.goal must be [x, y, theta], got {goal!r}")
    direction = ref.get("direction", "forward")
    if direction not in ("forward", "backward"):
        raise ValueError(f"scenario: reference.direction must be forward or backward, got {direction!r}")
    if kind != "goal" and not ref.get("curve"):
        raise ValueError(f"scenario: reference.curve is required for a {kind} reference")
    reference = ReferenceSpec(kind=kind, curve=ref.get("curve", ""), params=dict(ref.get("params", {}) or {}),
                              start_time=float(ref.get("start_time", 0.0)), direction=direction, goal=goal)
    strat = dict(data.get("strategy", {}))
    if not strat.get("name"):
        raise ValueError("scenario: strategy.name is required")
    strategy = StrategySpec(name=strat["name"], gains=dict(strat.get("gains", {}) or {}))
    return Scenario(name=str(data.get("name", default_name)), description=str(data.get("description", "")),
                    vehicle=vehicle, initial_state=initial, duration=duration, control_period=period,
                    reference=reference, strategy=strategy, raw=dict(data))


def load_scenario(name_or_path: str | os.PathLike, overrides: Sequence[str] = ()) -> Scenario:
    """Load, override and validate a scenario by name or path."""
    path = find_scenario(str(name_or_path))
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh) or {}
    data = apply_overrides(data, overrides)
    return parse_scenario(data, default_name=path.stem)
