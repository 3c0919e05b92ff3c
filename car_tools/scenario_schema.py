"""Every key of a scenario, declared once: its type, valid range, default and meaning (:data:`SCHEMA`).

The keys of ``reference.params`` come from the curve (:data:`car_control.curves.CURVES`) and those
of ``strategy.gains`` from the strategy's gains dataclass (:func:`children`); which ``reference.*``
keys a kind of reference uses comes from the table of kinds
(:data:`car_control.reference.kinds.REFERENCE_KINDS`). The checks that walk this table are in
:mod:`car_tools.scenario_check`; ``car list -v`` prints it (:func:`settable_keys`).
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import re
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from car_common.bounds import DEFAULT_BOUNDS
from car_control.reference.kinds import KIND_NAMES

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
    max_length: int = 0  # vector: when > 0, any length in [length, max_length]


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


def _trailers_ok(q: tuple[float, ...]) -> bool:
    return all(0 < d <= 100 for d in q)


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
    "vehicle.trailers": Key("vector", "a list of 0 to 5 lengths, each in (0, 100] m",
                            "d_1..d_N: on-axle trailers towed (hitch to axle), model rear_drive only", default=(),
                            length=0, max_length=5, check=_trailers_ok),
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
    "vehicle.actuators.steering_backlash": Key("number", "in [0, 0.5] rad", "steering play band width (a reversal "
                                               "loses it)", check=_in(0, 0.5)),
    "vehicle.actuators.steering_dead_zone": Key("number", "in [0, 10] rad/s", "|v2| commands below it do nothing",
                                                check=_in(0, 10)),
    "vehicle.actuators.drive_dead_zone": Key("number", "in [0, 10] m/s", "|v1| commands below it do nothing",
                                             check=_in(0, 10)),
    "vehicle.actuators.understeer_gradient": Key("number", "in [0, 1] rad", "K_us: curvature tan(phi)/(l + K_us "
                                                 "v1^2/g)", check=_in(0, 1)),
    "vehicle.noise": Key("mapping", "a mapping", "sensing: seeded Gaussian noise, bias, quantisation (overrides "
                         "the profile)", default={}),
    "vehicle.noise.position_std": Key("number", "in [0, 10] m", "position noise", check=_in(0, 10)),
    "vehicle.noise.heading_std": Key("number", "in [0, pi] rad", "heading noise", check=_in(0, math.pi)),
    "vehicle.noise.steering_std": Key("number", "in [0, pi] rad", "steering angle noise", check=_in(0, math.pi)),
    "vehicle.noise.seed": Key("integer", "an integer in [0, 2^32)", "noise seed", check=_in(0, 2 ** 32 - 1)),
    "vehicle.noise.x_bias": Key("number", "in [-10, 10] m", "constant offset of the measured x", check=_in(-10, 10)),
    "vehicle.noise.y_bias": Key("number", "in [-10, 10] m", "constant offset of the measured y", check=_in(-10, 10)),
    "vehicle.noise.heading_bias": Key("number", "in [-1, 1] rad", "constant offset of the measured theta",
                                      check=_in(-1, 1)),
    "vehicle.noise.steering_bias": Key("number", "in [-0.5, 0.5] rad", "constant offset of the measured phi",
                                       check=_in(-0.5, 0.5)),
    "vehicle.noise.position_resolution": Key("number", "in [0, 1] m", "quantisation step of measured x, y",
                                             check=_in(0, 1)),
    "vehicle.noise.heading_resolution": Key("number", "in [0, 0.5] rad", "quantisation step of measured theta",
                                            check=_in(0, 0.5)),
    "vehicle.noise.steering_resolution": Key("number", "in [0, 0.5] rad", "quantisation step of measured phi",
                                             check=_in(0, 0.5)),
    "initial_state": Key("vector", f"[x, y, theta, phi] (towing N trailers: or [x, y, theta, phi, theta_1..theta_N], "
                         f"absolute headings): finite, |x|, |y| <= {_W} m, |phi| <= {_MAX_PHI_RAD:g} rad",
                         "start (required, or initial_chained); with 4 values trailers start aligned with the car",
                         length=4, max_length=9, check=_state_ok),
    "initial_chained": Key("vector", f"[x1, x2, x3, x4]: finite, |x1|, |x4| <= {_W} m",
                           "start in chained coordinates (8) (instead of initial_state)", length=4,
                           check=_chained_ok),
    "duration": Key("number", f"in (0, {MAX_DURATION_S:g}] s", "run length in sim time", default=REQUIRED,
                    check=_in(0, MAX_DURATION_S, True)),
    "control_period": Key("number", "in [1e-05, 1] s", "period of control and of the trajectory", default=0.001,
                          check=_in(1e-5, 1.0)),
    "reference": Key("mapping", "a mapping", "what the car must do", default=REQUIRED),
    "reference.kind": Key("choice", ", ".join(KIND_NAMES[:-1]) + " or " + KIND_NAMES[-1],
                          "reference type (must suit the strategy)", default=REQUIRED, choices=lambda: KIND_NAMES),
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
    "strategy.wheelbase": Key("number", "in (0, 100] m", "the l the controller and planner believe (default: "
                              "vehicle.wheelbase)", check=_in(0, 100, True)),
}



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

