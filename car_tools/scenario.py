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

Every key is declared once, in :data:`SCHEMA` (type, valid range, default, meaning); the keys of
``reference.params`` come from the curve (:data:`car_control.curves.CURVES`) and those of
``strategy.gains`` from the strategy's gains dataclass. Unknown keys are refused with the nearest
known key suggested, required keys are required, and every error is one line naming the key and
its valid range (a ``ValueError``: ``car`` prints it and exits with code 2), before any work starts.
``car list -v`` prints the table (:func:`settable_keys`).
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import yaml

from car_common.bounds import DEFAULT_BOUNDS
from car_control.chained import from_chained
from car_sim.vehicle import VehicleConfig, realistic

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


#: Longest run a scenario may ask for, s: an hour of sim time.
MAX_DURATION_S = 3600.0
#: Most control periods a run may have. Every run holds its whole trajectory in memory (the
#: headless loop keeps 7 Python floats per step, about 0.2 kB, and the recorded bag and its export
#: as much again) and today's planner samples the reference every period (about 2.8 kB a sample in
#: the planner, issue 9); 1e6 steps (1000 s at 1 kHz, the ten-minute soak fits) keeps a run under
#: about 1 GB. Beyond it ``duration: 1e9`` would end in a MemoryError after minutes of work.
MAX_STEPS = 1_000_000
#: What a scenario name may be: a plain file name, so that ``runs/<name>`` stays inside ``runs/``.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,99}")


class ScenarioLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading ``1e9`` and ``1e-5`` as numbers (YAML 1.2) rather than strings."""


ScenarioLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def yaml_load(text: Any) -> Any:
    """``text`` (a string or stream) parsed with :class:`ScenarioLoader`."""
    return yaml.load(text, Loader=ScenarioLoader)  # noqa: S506 - a SafeLoader subclass


#: Marks a key that must be given.
REQUIRED = "required"

_WORKSPACE_M = DEFAULT_BOUNDS.workspace
_MAX_PHI_RAD = DEFAULT_BOUNDS.max_steering_angle


@dataclass(frozen=True)
class Key:
    """One scenario key: its type, valid range (text and check), default and meaning.

    ``kind``: number, integer, string, choice, vector (``length`` numbers), mapping, or the two
    mappings whose keys are not in this table: params (the curve's) and gains (the strategy's).
    ``check`` gets the typed value (a float, int, str or tuple of floats) and says if it is valid.
    ``default`` is :data:`REQUIRED`, None (optional, no value) or the value used when absent.
    """

    kind: str
    valid: str
    doc: str
    default: Any = None
    check: Callable[[Any], bool] = lambda _: True
    choices: Callable[[], Sequence[str]] = tuple
    length: int = 0
    allow_inf: bool = False


def _in(lo: float, hi: float, lo_open: bool = False) -> Callable[[float], bool]:
    return lambda x: (lo < x if lo_open else lo <= x) and x <= hi


def _models() -> Sequence[str]:
    from car_sim.models import MODELS
    return sorted(MODELS)


def _curves() -> Sequence[str]:
    from car_control.curves import curve_names
    return curve_names()


def _strategies() -> Sequence[str]:
    from car_control.strategies import strategy_names
    return strategy_names()


def _state_ok(q: tuple[float, ...]) -> bool:
    return abs(q[0]) <= _WORKSPACE_M and abs(q[1]) <= _WORKSPACE_M and abs(q[3]) <= _MAX_PHI_RAD


def _chained_ok(q: tuple[float, ...]) -> bool:
    return abs(q[0]) <= _WORKSPACE_M and abs(q[3]) <= _WORKSPACE_M


def _goal_ok(q: tuple[float, ...]) -> bool:
    return abs(q[0]) <= _WORKSPACE_M and abs(q[1]) <= _WORKSPACE_M


_W = f"{_WORKSPACE_M:g}"
#: Every key of a scenario, by its dotted name, in the order they are checked.
SCHEMA: dict[str, Key] = {
    "name": Key("string", "a file name: letters, digits, _ . + - (no /, at most 100)",
                "the run's name; outputs go to runs/<name> (default: the file's name)",
                check=lambda s: NAME_PATTERN.fullmatch(s) is not None),
    "description": Key("string", "text", "what the scenario shows", default=""),
    "vehicle": Key("mapping", "a mapping", "the simulated car", default={}),
    "vehicle.model": Key("choice", "a model name", "kinematic model", default="rear_drive", choices=_models),
    "vehicle.wheelbase": Key("number", "in (0, 100] m", "l, rear to front axle", default=1.0, check=_in(0, 100, True)),
    "vehicle.wheel_radius": Key("number", "in (0, 10] m", "rear wheel radius for joint_states", default=0.3,
                                check=_in(0, 10, True)),
    "vehicle.substeps": Key("integer", "an integer in [1, 1000]", "RK4 substeps per control period", default=4,
                            check=_in(1, 1000)),
    "vehicle.profile": Key("choice", "ideal or realistic", "realistic: every actuator and noise option on",
                           default="ideal", choices=lambda: ("ideal", "realistic")),
    "vehicle.actuators": Key("mapping", "a mapping", "actuator non-idealities (override the profile)", default={}),
    "vehicle.actuators.steering_angle_limit": Key("number", "in (0, pi/2) rad or .inf", "|phi| bound",
                                                  check=lambda x: x == math.inf or 0 < x < math.pi / 2,
                                                  allow_inf=True),
    "vehicle.actuators.steering_rate_limit": Key("number", "> 0 rad/s or .inf", "|phi'| bound",
                                                 check=lambda x: x > 0, allow_inf=True),
    "vehicle.actuators.speed_limit": Key("number", "> 0 m/s or .inf", "|v1| bound", check=lambda x: x > 0,
                                         allow_inf=True),
    "vehicle.actuators.steering_time_constant": Key("number", "in [0, 10] s", "first-order steering lag",
                                                    check=_in(0, 10)),
    "vehicle.actuators.command_delay": Key("number", "in [0, 10] s", "transport delay of drive commands",
                                           check=_in(0, 10)),
    "vehicle.noise": Key("mapping", "a mapping", "seeded Gaussian odometry noise (overrides the profile)",
                         default={}),
    "vehicle.noise.position_std": Key("number", "in [0, 10] m", "position noise", check=_in(0, 10)),
    "vehicle.noise.heading_std": Key("number", "in [0, pi] rad", "heading noise", check=_in(0, math.pi)),
    "vehicle.noise.steering_std": Key("number", "in [0, pi] rad", "steering angle noise", check=_in(0, math.pi)),
    "vehicle.noise.seed": Key("integer", "an integer in [0, 2^32)", "noise seed", check=_in(0, 2 ** 32 - 1)),
    "initial_state": Key("vector", f"[x, y, theta, phi]: finite, |x|, |y| <= {_W} m, |phi| <= {_MAX_PHI_RAD:g} rad",
                         "start (required, or initial_chained)", length=4, check=_state_ok),
    "initial_chained": Key("vector", f"[x1, x2, x3, x4]: finite, |x1|, |x4| <= {_W} m",
                           "start in chained coordinates (8) (instead of initial_state)", length=4,
                           check=_chained_ok),
    "duration": Key("number", f"in (0, {MAX_DURATION_S:g}] s", "run length in sim time", default=REQUIRED,
                    check=_in(0, MAX_DURATION_S, True)),
    "control_period": Key("number", "in [1e-05, 1] s", "period of control and of the trajectory", default=0.001,
                          check=_in(1e-5, 1.0)),
    "reference": Key("mapping", "a mapping", "what the car must do", default=REQUIRED),
    "reference.kind": Key("choice", "trajectory, path or goal", "reference type (must suit the strategy)",
                          default=REQUIRED, choices=lambda: ("trajectory", "path", "goal")),
    "reference.curve": Key("choice", "a curve name", "flat output (required for trajectory and path)",
                           choices=_curves),
    "reference.params": Key("params", "a mapping", "the curve's parameters (car list -v)", default={}),
    "reference.start_time": Key("number", f"in [-{MAX_DURATION_S:g}, {MAX_DURATION_S:g}] s",
                                "sim time at which the curve starts (trajectory, path)", default=0.0,
                                check=_in(-MAX_DURATION_S, MAX_DURATION_S)),
    "reference.direction": Key("choice", "forward or backward", "drive the curve forwards or backwards",
                               default="forward", choices=lambda: ("forward", "backward")),
    "reference.goal": Key("vector", f"[x, y, theta]: finite, |x|, |y| <= {_W} m", "goal pose (required for goal)",
                          length=3, check=_goal_ok),
    "strategy": Key("mapping", "a mapping", "the control law", default=REQUIRED),
    "strategy.name": Key("choice", "a strategy name (car list)", "the control law", default=REQUIRED,
                         choices=_strategies),
    "strategy.gains": Key("gains", "a mapping", "the strategy's gains (car list -v)", default={}),
}

#: Keys that only one kind of reference uses.
_GOAL_ONLY = ("goal",)
_CURVE_ONLY = ("curve", "params", "start_time", "direction")


def _parent(dotted: str) -> str:
    return dotted.rpartition(".")[0]


def _leaf(dotted: str) -> str:
    return dotted.rpartition(".")[2]


def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _plain(text: str) -> str:
    """``text`` as is when printable, else its repr (so that an error stays on one line)."""
    return text if text.isprintable() else repr(text)


def _fail(dotted: str, valid: str, value: Any) -> ValueError:
    return ValueError(f"scenario: {dotted} must be {valid}, got {_short(value)}")


def _dynamic_children(path: str, data: Mapping[str, Any]) -> list[str] | None:
    """The keys of ``reference.params`` (from the curve) or ``strategy.gains`` (from the
    strategy's gains); None when the curve or strategy is not (yet) a known name."""
    section = data.get(path.partition(".")[0])
    if not isinstance(section, Mapping):
        return None
    if path == "reference.params":
        from car_control.curves import CURVES
        cls = CURVES.get(section.get("curve")) if isinstance(section.get("curve"), str) else None
        return sorted(cls.spec) if cls is not None else None
    name = section.get("name")
    if not isinstance(name, str) or name not in _strategies():
        return None
    from car_control.strategies import strategy_class
    return sorted(f.name for f in dataclasses.fields(strategy_class(name).Gains))


def children(path: str, data: Mapping[str, Any]) -> list[str] | None:
    """The keys a mapping at ``path`` may hold (None: not known, or ``path`` is not a mapping)."""
    key = SCHEMA.get(path) if path else Key("mapping", "a mapping", "the scenario")
    if key is None:
        return None
    if key.kind in ("params", "gains"):
        return _dynamic_children(path, data)
    if key.kind != "mapping":
        return None
    return [_leaf(k) for k in SCHEMA if _parent(k) == path]


def unknown_key_error(parent: str, leaf: Any, known: Sequence[str], source: str = "scenario") -> ValueError:
    """``unknown key ...; did you mean ...?`` (difflib's nearest known key), on one line.
    ``parent`` is the (known) dotted path of the mapping, ``leaf`` the key found in it."""
    close = difflib.get_close_matches(str(leaf), list(known), n=1, cutoff=0.6)
    hint = f"; did you mean {_join(parent, close[0])!r}?" if close else ""
    where = f"under {parent}" if parent else "at the top"
    return ValueError(f"{source}: unknown key {_short(_join(parent, leaf))}{hint} (known {where}: {', '.join(known)})")


def _typed(dotted: str, key: Key, value: Any) -> Any:
    """``value`` checked against ``key``: its type, then its range. Returns the typed value."""
    if key.kind in ("mapping", "params", "gains"):
        if value is None:
            return {}
        if not isinstance(value, Mapping):
            raise _fail(dotted, "a mapping", value)
        return dict(value)
    if key.kind == "number":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _fail(dotted, f"a number {key.valid}", value)
        number = float(value)
        if math.isnan(number) or (math.isinf(number) and not (key.allow_inf and number > 0)):
            raise _fail(dotted, key.valid, value)
        typed: Any = number
    elif key.kind == "integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise _fail(dotted, key.valid, value)
        typed = value
    elif key.kind in ("string", "choice"):
        if not isinstance(value, str):
            raise _fail(dotted, f"a string ({key.valid})" if key.kind == "choice" else key.valid, value)
        if key.kind == "choice" and value not in key.choices():
            close = difflib.get_close_matches(value, list(key.choices()), n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ValueError(f"scenario: {dotted} must be one of {', '.join(key.choices())}, "
                             f"got {_short(value)}{hint}")
        typed = value
    elif key.kind == "vector":
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple)) \
                or len(value) != key.length:
            raise _fail(dotted, key.valid, value)
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in value):
            raise _fail(dotted, key.valid, value)
        typed = tuple(float(v) for v in value)
    else:  # pragma: no cover - the table holds only the kinds above
        raise AssertionError(key.kind)
    if not key.check(typed):
        raise _fail(dotted, key.valid, value)
    return typed


def _check_mapping(path: str, value: Mapping[str, Any], data: Mapping[str, Any]) -> dict[str, Any]:
    """The checked keys of the mapping at ``path`` (defaults filled in; absent optional keys left out)."""
    known = children(path, data) or []
    for k in value:
        if not isinstance(k, str) or k not in known:
            raise unknown_key_error(path, k, known)
    out: dict[str, Any] = {}
    for leaf in known:
        dotted = _join(path, leaf)
        key = SCHEMA[dotted]
        if leaf in value:
            out[leaf] = _typed(dotted, key, value[leaf])
            if key.kind == "mapping":
                out[leaf] = _check_mapping(dotted, out[leaf], data)
        elif key.default is REQUIRED:
            raise ValueError(f"scenario: {dotted} is required ({key.doc}: {key.valid})")
        elif key.default is not None:
            out[leaf] = copy.deepcopy(key.default)
            if key.kind == "mapping":
                out[leaf] = _check_mapping(dotted, out[leaf], data)
    return out


def check_scenario_data(data: Any) -> dict[str, Any]:
    """``data`` (a scenario as read from YAML) checked against :data:`SCHEMA` and the rules
    between keys; returns the checked mapping, defaults filled in. Raises a one-line ValueError."""
    if not isinstance(data, Mapping):
        raise ValueError(f"scenario: must be a mapping of keys (name, vehicle, initial_state, duration, "
                         f"reference, strategy, ...), got {type(data).__name__} {_short(data, 40)}")
    clean = _check_mapping("", data, data)
    has_state, has_chained = "initial_state" in clean, "initial_chained" in clean
    if has_state == has_chained:
        raise ValueError("scenario: give exactly one of initial_state [x, y, theta, phi] or initial_chained "
                         f"[x1, x2, x3, x4], got {'both' if has_state else 'neither'}")
    steps = int(round(clean["duration"] / clean["control_period"]))
    if not 1 <= steps <= MAX_STEPS:
        raise ValueError(f"scenario: duration / control_period must be 1 to {MAX_STEPS} steps, got "
                         f"{clean['duration']:g} s / {clean['control_period']:g} s = {steps} steps")
    _check_reference(clean["reference"], data["reference"])
    _check_strategy(clean["strategy"], clean["reference"]["kind"], clean["vehicle"]["wheelbase"])
    return clean


def _check_reference(ref: dict[str, Any], given_ref: Mapping[str, Any]) -> None:
    """Rules between the reference keys; ``given_ref`` is the mapping as written (no defaults)."""
    kind = ref["kind"]
    unused = _CURVE_ONLY if kind == "goal" else _GOAL_ONLY
    given = [k for k in unused if k in given_ref]
    if given:
        raise ValueError(f"scenario: reference.{given[0]} is not used by a {kind} reference")
    for k in unused:
        ref.pop(k, None)
    if kind == "goal":
        if "goal" not in ref:
            raise ValueError(f"scenario: reference.goal is required for a goal reference "
                             f"({SCHEMA['reference.goal'].valid})")
        return
    if "curve" not in ref:
        raise ValueError(f"scenario: reference.curve is required for a {kind} reference "
                         f"(one of {', '.join(_curves())})")
    from car_control.curves import make_curve
    try:
        make_curve(ref["curve"], ref["params"], ref["direction"])
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise ValueError(f"scenario: reference.params: {_one_line(exc)}") from None


def _check_strategy(strat: dict[str, Any], reference_kind: str, wheelbase: float) -> None:
    from car_control.strategies import make_strategy
    try:
        strategy = make_strategy(strat["name"], wheelbase, strat["gains"])
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise ValueError(f"scenario: strategy.gains: {_one_line(exc)}") from None
    kind = getattr(strategy.reference_kind, "value", strategy.reference_kind)
    if kind != reference_kind:
        raise ValueError(f"strategy {strat['name']} needs a {kind} reference, the scenario gives reference.kind "
                         f"{reference_kind}")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def settable_keys() -> list[tuple[str, str, str]]:
    """(dotted key, valid range, meaning) of every key ``--set`` accepts, curve parameters
    (``reference.params.<name>``, per curve) included; the gains are listed per strategy."""
    from car_control.curves import CURVES

    rows = [(k, key.valid, key.doc) for k, key in SCHEMA.items() if key.kind not in ("mapping", "params", "gains")]
    for name in sorted(CURVES):
        for param, (default, _, valid) in CURVES[name].spec.items():
            rows.append((f"reference.params.{param}", valid, f"curve {name}, default {default:g}"))
    return rows


#: ``--set`` of one start key replaces the other one a scenario file gives.
ALTERNATIVE_STARTS = {"initial_state": "initial_chained", "initial_chained": "initial_state"}


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """A copy of ``data`` with each ``key.sub=value`` applied (value parsed as YAML); every key
    is checked against :data:`SCHEMA` (unknown keys refused with the nearest known one)."""
    if not isinstance(data, Mapping):
        check_scenario_data(data)  # raises: not a mapping
    data = copy.deepcopy(dict(data))
    keys: list[tuple[str, list[str]]] = []
    for item in overrides:
        key, eq, raw = item.partition("=")
        parts = key.strip().split(".")
        if not eq or not all(parts):
            raise ValueError(f"--set takes key=value with a dotted key such as duration=3, got {_short(item)}")
        try:
            value = yaml_load(raw)
        except yaml.YAMLError as exc:
            raise ValueError(f"--set {_plain(key)}: the value is not valid YAML: {_one_line(exc)}") from None
        node = data
        for i, part in enumerate(parts[:-1]):
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"--set {_plain(key)}: {_plain('.'.join(parts[:i + 1]))} is not a mapping in the scenario")
        node[parts[-1]] = value
        if parts[0] in ALTERNATIVE_STARTS and len(parts) == 1:
            # The two ways to give the start are alternatives: setting one replaces the other.
            data.pop(ALTERNATIVE_STARTS[parts[0]], None)
        keys.append((key.strip(), parts))
    for key, parts in keys:
        _check_key_path(key, parts, data)
    return data


def _check_key_path(key: str, parts: list[str], data: Mapping[str, Any]) -> None:
    """Refuse a ``--set`` key the schema does not know, naming the nearest known key."""
    path = ""
    for part in parts:
        known = children(path, data)
        if known is None:
            if SCHEMA.get(path) is not None and SCHEMA[path].kind in ("params", "gains"):
                return  # the curve or strategy name is itself wrong: its own check says so
            raise ValueError(f"--set {_plain(key)}: {path} is not a mapping ({SCHEMA[path].valid})")
        if part not in known:
            raise unknown_key_error(path, part, known, source=f"--set {_plain(key)}")
        path = _join(path, part)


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


def _vehicle(v: Mapping[str, Any]) -> VehicleConfig:
    """The vehicle of a checked ``vehicle`` mapping: the profile, then each actuator / noise key."""
    config = VehicleConfig(wheelbase=v["wheelbase"], model=v["model"], wheel_radius=v["wheel_radius"],
                           substeps=v["substeps"])
    if v["profile"] == "realistic":
        config = realistic(config)
    noise_names = {"position_std": "position_std", "heading_std": "heading_std", "steering_std": "steering_std",
                   "seed": "seed"}
    actuators = replace(config.actuators, **v["actuators"])
    noise = replace(config.noise, **{noise_names[k]: x for k, x in v["noise"].items()})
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
        initial = clean["initial_state"]
    ref = clean["reference"]
    reference = ReferenceSpec(kind=ref["kind"], curve=ref.get("curve", ""), params=dict(ref.get("params", {})),
                              start_time=ref.get("start_time", 0.0), direction=ref.get("direction", "forward"),
                              goal=ref.get("goal", (0.0, 0.0, 0.0)))
    strat = clean["strategy"]
    strategy = StrategySpec(name=strat["name"], gains=dict(strat["gains"]))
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

    problem = initial_state_problem(DEFAULT_BOUNDS, initial)
    if problem:
        source = "initial_chained gives a start outside the bounds: " if chained else ""
        raise ValueError(f"scenario: {source}{_one_line(problem)}")
    try:
        built = build_reference_from_spec(reference, wheelbase, clean["control_period"], clean["duration"])
        problem = reference_points_problem(DEFAULT_BOUNDS, built)
    except (ValueError, TypeError, ArithmeticError) as exc:
        problem = _one_line(exc)
    if problem:
        raise ValueError(f"scenario: reference: {problem}")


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
