"""A scenario mapping checked against :data:`car_tools.scenario_schema.SCHEMA`, and ``--set`` overrides.

Unknown keys are refused with the nearest known key suggested, required keys are required, and
every error is one line naming the key and its valid range (a ``ValueError``: ``car`` prints it and
exits with code 2), before any work starts. The rules between keys: one start, a number of steps
within bounds, the reference keys of its kind (:data:`car_control.reference.kinds.REFERENCE_KINDS`),
a strategy that takes that kind.
"""
from __future__ import annotations

import copy
import difflib
import math
import re
from typing import Any, Mapping, Sequence

import yaml

from car_control.reference.kinds import REFERENCE_KINDS, ReferenceKind
from car_tools.scenario_schema import (
    MAX_STEPS,
    REQUIRED,
    SCHEMA,
    Key,
    _fail,
    _join,
    _one_line,
    _plain,
    _short,
    children,
    unknown_key_error,
)


class ScenarioLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading ``1e9`` and ``1e-5`` as numbers (YAML 1.2) rather than strings."""


ScenarioLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def yaml_load(text: Any) -> Any:
    """``text`` (a string or stream) parsed with :class:`ScenarioLoader`."""
    return yaml.load(text, Loader=ScenarioLoader)  # noqa: S506 - a SafeLoader subclass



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
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple)):
            raise _fail(dotted, key.valid, value)
        if (len(value) != key.length) if not key.max_length else not key.length <= len(value) <= key.max_length:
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
    _check_trailers(clean)
    steps = int(round(clean["duration"] / clean["control_period"]))
    if not 1 <= steps <= MAX_STEPS:
        raise ValueError(f"scenario: duration / control_period must be 1 to {MAX_STEPS} steps, got "
                         f"{clean['duration']:g} s / {clean['control_period']:g} s = {steps} steps")
    _check_reference(clean["reference"], data["reference"])
    _check_strategy(clean["strategy"], clean["reference"]["kind"],
                    clean["strategy"].get("wheelbase", clean["vehicle"]["wheelbase"]),
                    tuple(clean["vehicle"].get("trailers", ())), clean["reference"].get("curve"))
    return clean


def _check_trailers(clean: dict[str, Any]) -> None:
    """Rules of a car towing trailers: model rear_drive, a start of 4 or 4 + N values, no initial_chained."""
    trailers = clean["vehicle"].get("trailers", ())
    n = len(trailers)
    if n and clean["vehicle"]["model"] != "rear_drive":
        raise ValueError(f"scenario: vehicle.trailers need vehicle.model rear_drive (the N-trailer model extends "
                         f"eq. (4)), got {clean['vehicle']['model']}")
    if n and "initial_chained" in clean:
        raise ValueError("scenario: initial_chained is the car's chained form (8) and cannot place trailers; "
                         "give initial_state [x, y, theta, phi] or [x, y, theta, phi, theta_1..theta_N] with "
                         "vehicle.trailers")
    if "initial_state" in clean and len(clean["initial_state"]) not in (4, 4 + n):
        sizes = "4 values [x, y, theta, phi]" + (f" or {4 + n} with the {n} trailer headings" if n else "")
        raise ValueError(f"scenario: initial_state must be {sizes} (vehicle.trailers has {n}), got "
                         f"{len(clean['initial_state'])} values")


def _check_reference(ref: dict[str, Any], given_ref: Mapping[str, Any]) -> None:
    """Rules between the reference keys; ``given_ref`` is the mapping as written (no defaults)."""
    kind = ReferenceKind(ref["kind"])
    row = REFERENCE_KINDS[kind]
    unused = [k for k in children("reference", ref) or [] if k != "kind" and k not in row.keys]
    given = [k for k in unused if k in given_ref]
    if given:
        raise ValueError(f"scenario: reference.{given[0]} is not used by a {kind} reference")
    for k in unused:
        ref.pop(k, None)
    if row.required not in ref:
        key = SCHEMA[f"reference.{row.required}"]
        valid = f"one of {', '.join(key.choices())}" if key.kind == "choice" else key.valid
        raise ValueError(f"scenario: reference.{row.required} is required for a {kind} reference ({valid})")
    if "curve" not in row.keys:
        return
    from car_control.curves import make_curve
    try:
        make_curve(ref["curve"], ref["params"], ref["direction"])
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise ValueError(f"scenario: reference.params: {_one_line(exc)}") from None


#: Strategy checks that passed, by (name, gains, wheelbase, reference kind): building a strategy
#: (an LQR's Riccati solution, an MPC's QP) is the costly part of checking a scenario, and a sweep
#: checks the same strategy for every one of its runs. Bounded; a check that fails is never kept.
_STRATEGY_OK: dict[str, None] = {}
_STRATEGY_OK_MAX = 256


def _check_strategy(strat: dict[str, Any], reference_kind: ReferenceKind, wheelbase: float,
                    trailers: tuple[float, ...] = (), curve: str | None = None) -> None:
    import json

    key = json.dumps([strat["name"], strat["gains"], wheelbase, str(reference_kind), list(trailers), curve],
                     sort_keys=True, default=repr)
    if key in _STRATEGY_OK:
        return
    _check_strategy_once(strat, reference_kind, wheelbase, trailers, curve)
    if len(_STRATEGY_OK) >= _STRATEGY_OK_MAX:
        _STRATEGY_OK.clear()
    _STRATEGY_OK[key] = None


def _check_strategy_once(strat: dict[str, Any], reference_kind: ReferenceKind, wheelbase: float,
                         trailers: tuple[float, ...] = (), curve: str | None = None) -> None:
    from car_control.strategies import make_strategy, strategy_class
    accepted = getattr(strategy_class(strat["name"]), "accepted_curves", ())
    if accepted and curve and curve not in accepted:
        raise ValueError(f"strategy {strat['name']} follows reference.curve {' or '.join(accepted)} only, "
                         f"the scenario gives {curve}")
    if getattr(strategy_class(strat["name"]), "uses_trailers", False) and not trailers:
        raise ValueError(f"scenario: strategy {strat['name']} controls a car towing trailers: give "
                         "vehicle.trailers (1 to 5 lengths, m)")
    try:
        strategy = make_strategy(strat["name"], wheelbase, strat["gains"], trailers=trailers)
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise ValueError(f"scenario: strategy.gains: {_one_line(exc)}") from None
    kind = ReferenceKind(strategy.reference_kind)
    if kind is not ReferenceKind(reference_kind):
        raise ValueError(f"strategy {strat['name']} needs a {kind} reference, the scenario gives reference.kind "
                         f"{reference_kind}")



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
                raise ValueError(f"--set {_plain(key)}: {_plain('.'.join(parts[:i + 1]))} "
                                 f"is not a mapping in the scenario")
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

