"""Scenario files: what one run is (vehicle, start, reference, strategy, durations, rates).

A scenario is a YAML file in ``config/scenarios/``::

    name: fig05_approxlin_sinusoid
    description: Figs. 5-7, approximate linearisation tracking a sinusoid
    vehicle: {model: rear_drive, wheelbase: 1.0, substeps: 4, profile: ideal}  # or realistic
    # towing: vehicle: {model: rear_drive, wheelbase: 1.0, trailers: [d_1, ..., d_N]}  (0-5, m)
    initial_state: [x, y, theta, phi]          # or initial_chained: [x1, x2, x3, x4] (no trailers)
    # towing: [x, y, theta, phi] (trailers aligned) or [x, y, theta, phi, theta_1, ..., theta_N]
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

Every key is declared once, in :data:`car_tools.scenario_schema.SCHEMA` (type, valid range, default,
meaning); the keys of ``reference.params`` come from the curve (:data:`car_control.curves.CURVES`)
and those of ``strategy.gains`` from the strategy's gains dataclass. Unknown keys are refused with
the nearest known key suggested, required keys are required, and every error is one line naming
the key and its valid range (a ``ValueError``: ``car`` prints it and exits with code 2), before any
work starts (:mod:`car_tools.scenario_check`). ``car list -v`` prints the table
(:func:`car_tools.scenario_schema.settable_keys`).

This module finds, reads and parses scenario files into a :class:`Scenario`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from car_control.chained import from_chained
from car_control.reference.kinds import ReferenceKind
from car_sim.vehicle import VehicleConfig, full_state, realistic
from car_tools.scenario_check import _one_line, _short, apply_overrides, check_scenario_data, yaml_load
from car_tools.scenario_schema import NAME_PATTERN, SCHEMA

PACKAGE = "car_like_robot"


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


@dataclass(frozen=True)
class ReferenceSpec:
    """The reference of a scenario: its kind and the ``reference.*`` keys it is built from
    (:func:`car_control.reference.kinds.build_reference_from_spec`)."""

    kind: ReferenceKind
    curve: str = ""
    params: Mapping[str, Any] = field(default_factory=dict)
    start_time: float = 0.0
    direction: str = "forward"
    goal: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class StrategySpec:
    name: str
    gains: Mapping[str, Any] = field(default_factory=dict)
    wheelbase: float | None = None  # the controller's (and planner's) l, m; None: the vehicle's


def controller_wheelbase(s: "Scenario") -> float:
    """The wheelbase the controller and planner believe, m: ``strategy.wheelbase`` or the car's."""
    return s.vehicle.wheelbase if s.strategy.wheelbase is None else s.strategy.wheelbase


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    vehicle: VehicleConfig
    #: (x, y, theta, phi), and the trailer headings theta_1..theta_N (rad) when vehicle.trailers is set
    initial_state: tuple[float, ...]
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

    @property
    def trailers(self) -> tuple[float, ...]:
        """d_1..d_N (m) of the towed trailers (``vehicle.trailers``); () for the car alone."""
        return self.vehicle.trailers


def _vehicle(v: Mapping[str, Any]) -> VehicleConfig:
    """The vehicle of a checked ``vehicle`` mapping: the profile, then each actuator / noise key."""
    config = VehicleConfig(wheelbase=v["wheelbase"], model=v["model"], wheel_radius=v["wheel_radius"],
                           substeps=v["substeps"], trailers=tuple(v.get("trailers", ())))
    if v["profile"] == "realistic":
        config = realistic(config)
    actuators = replace(config.actuators, **v["actuators"])
    noise = replace(config.noise, **v["noise"])
    config = replace(config, actuators=actuators, noise=noise)
    config.validate()
    return config


def parse_scenario(data: Any, default_name: str = "scenario") -> Scenario:
    """Check a scenario mapping against :data:`SCHEMA`; errors (ValueError, one line) name the key
    and its valid range."""
    clean = check_scenario_data(data)
    name = clean.get("name", default_name)
    if NAME_PATTERN.fullmatch(str(name)) is None:
        raise ValueError(f"scenario: name (here from the file name) must be {SCHEMA['name'].valid}, got "
                         f"{_short(name)}; add a name: key")
    vehicle = _vehicle(clean["vehicle"])
    if "initial_chained" in clean:
        initial = from_chained(*clean["initial_chained"], vehicle.wheelbase)
    else:
        initial = full_state(clean["initial_state"], vehicle.trailers)
    ref = clean["reference"]
    reference = ReferenceSpec(kind=ReferenceKind(ref["kind"]), curve=ref.get("curve", ""),
                              params=dict(ref.get("params", {})), start_time=ref.get("start_time", 0.0),
                              direction=ref.get("direction", "forward"), goal=ref.get("goal", (0.0, 0.0, 0.0)))
    strat = clean["strategy"]
    strategy = StrategySpec(name=strat["name"], gains=dict(strat["gains"]), wheelbase=strat.get("wheelbase"))
    _check_within_bounds(initial, "initial_chained" in clean, reference, vehicle.wheelbase, clean)
    return Scenario(name=str(name), description=clean["description"], vehicle=vehicle,
                    initial_state=tuple(initial), duration=clean["duration"],
                    control_period=clean["control_period"], reference=reference, strategy=strategy,
                    raw=dict(data))


def _check_within_bounds(initial: Sequence[float], chained: bool, reference: ReferenceSpec, wheelbase: float,
                         clean: Mapping[str, Any]) -> None:
    """The start and the reference within the input guard's default bounds (car_common.bounds), which
    every node applies: a run that would start or lead outside them is refused before it starts."""
    from car_common.bounds import DEFAULT_BOUNDS, reference_points_problem
    from car_control.reference.kinds import build_reference_from_spec
    from car_sim.vehicle import initial_state_problem

    problem = initial_state_problem(DEFAULT_BOUNDS, initial[:4])
    if problem:
        source = "initial_chained gives a start outside the bounds: " if chained else ""
        raise ValueError(f"scenario: {source}{_one_line(problem)}")
    key = repr((reference, wheelbase, clean["control_period"], clean["duration"]))
    problem = _REFERENCE_PROBLEMS.get(key)
    if problem is None:
        try:
            built = build_reference_from_spec(reference, wheelbase, clean["control_period"], clean["duration"])
            problem = reference_points_problem(DEFAULT_BOUNDS, built)
        except (ValueError, TypeError, ArithmeticError) as exc:
            problem = _one_line(exc)
        if len(_REFERENCE_PROBLEMS) >= _REFERENCE_PROBLEMS_MAX:
            _REFERENCE_PROBLEMS.clear()
        _REFERENCE_PROBLEMS[key] = problem
    if problem:
        raise ValueError(f"scenario: reference: {problem}")


#: The bounds check of each reference already built, by (spec, wheelbase, period, duration): ''
#: or the refusal. Building a path (local fits at every node) is the costly part of checking a
#: scenario, and a sweep checks the same reference for many runs. Bounded.
_REFERENCE_PROBLEMS: dict[str, str] = {}
_REFERENCE_PROBLEMS_MAX = 64


def read_scenario_file(path: str | os.PathLike) -> Any:
    """The YAML of a scenario file; unreadable files and broken YAML give a one-line ValueError."""
    try:
        with open(path, encoding="utf-8") as fh:
            return yaml_load(fh)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or _one_line(exc)
        raise ValueError(f"{path}: not valid YAML{where}: {_one_line(problem)}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read the scenario: {_one_line(exc)}") from None


def load_scenario(name_or_path: str | os.PathLike, overrides: Sequence[str] = ()) -> Scenario:
    """Load, override and validate a scenario by name or path."""
    path = find_scenario(str(name_or_path))
    data = read_scenario_file(path)
    if data is None:
        raise ValueError(f"{path}: the scenario file is empty")
    data = apply_overrides(data, overrides)
    return parse_scenario(data, default_name=path.stem)
