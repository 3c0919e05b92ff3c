"""The controller's parameters: its own, and every gain of every registered strategy (pure, no ROS).

Declared as :class:`car_common.parameters.Spec` (the node declares them with
:func:`car_common.ros.params.declare`); the gains ``<strategy>.<gain>`` come from each strategy's
``Gains`` dataclass (:func:`car_control.strategies.base.gain`). From the same declarations:
``--help`` (:func:`describe_parameters`), ``config/strategies/<name>.yaml``
(:func:`strategy_params_yaml`, written by ``car params --write``) and the ``--ros-args`` that start
the controller with given values (:func:`controller_arguments`).
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, Callable, Mapping

from car_common.bounds import bound_specs
from car_common.parameters import FLOAT_LIST, Spec, help_line
from car_control import strategies as registry
from car_control.reference.kinds import ReferenceKind
from car_control.strategies.base import Strategy, gain_spec, gain_specs

LOCKSTEP, REALTIME = "lockstep", "realtime"
MODES = (LOCKSTEP, REALTIME)
DEFAULT_STRATEGY = "approximate_linearization"
#: Changing one of these (or a gain of the active strategy) builds a new strategy.
REBUILDING = frozenset({"strategy", "wheelbase"})
#: The folder of the strategies' parameter files (``config/strategies/<name>.yaml``).
STRATEGY_PARAMS_DIR = Path(__file__).resolve().parents[2] / "config" / "strategies"

#: The controller's own parameters (``strategy`` gets its check in :func:`controller_specs`).
PARAMETERS = [
    Spec("strategy", DEFAULT_STRATEGY, "Control law, by registry name (car list strategies).", read_only=False),
    Spec("wheelbase", 1.0, "Wheelbase l of the car.", "m", minimum=0.0, exclusive_minimum=True, read_only=False),
    Spec("mode", LOCKSTEP, "lockstep: answer every state; realtime: a timer at the control rate.",
         choices=MODES),
    Spec("trailers", [], "Lengths d_1..d_N of the towed on-axle trailers, hitch to axle (at most 5; empty: none); "
         "the hitch angles come as hitch_1..hitch_N on joint_states.", "m", type=FLOAT_LIST, minimum=0.0,
         exclusive_minimum=True, maximum=100.0),
    Spec("control_period", 0.001, "Realtime command period (node clock).", "s", minimum=1e-5, maximum=1.0),
    Spec("reference_timeout", 1.0, "Missing reference: lockstep wait (wall s); trajectory stale after its end "
         "+ this (sim s).", "s", minimum=0.0, exclusive_minimum=True, read_only=False),
    Spec("state_timeout", 0.5, "Realtime: a state older than this (node clock) is stale.", "s", minimum=0.0,
         exclusive_minimum=True, read_only=False),
    *bound_specs(read_only=True),
]


def discover_strategies() -> tuple[dict[str, type[Strategy]], dict[str, str]]:
    """``(available, unavailable)``: classes by name, and the import error of those that failed."""
    available: dict[str, type[Strategy]] = {}
    unavailable: dict[str, str] = {}
    for name in registry.strategy_names():
        try:
            available[name] = registry.strategy_class(name)
        except Exception as exc:  # noqa: BLE001 - one broken module must not stop the others
            unavailable[name] = f"{type(exc).__name__}: {exc}"
    return available, unavailable


def strategy_check(available: Mapping[str, Any], unavailable: Mapping[str, str]) -> Callable[[Any], str]:
    """The check of ``strategy``: what is wrong with a name (unknown, or its module failed to import)."""
    known = ", ".join(available) or "(none)"

    def problem(name: Any) -> str:
        if name in available:
            return ""
        if name in unavailable:
            return f"{name!r} is unavailable ({unavailable[name]}); available strategies: {known}"
        return f"unknown strategy {name!r}; known strategies: {known}"

    return problem


def controller_specs(available: Mapping[str, type[Strategy]], unavailable: Mapping[str, str]) -> list[Spec]:
    """Every parameter of the node: its own, then ``<strategy>.<gain>`` of every available strategy."""
    own = [dataclasses.replace(s, check=strategy_check(available, unavailable), check_text="a registered strategy")
           if s.name == "strategy" else s for s in PARAMETERS]
    return own + [s for name, cls in available.items() for s in gain_specs(cls.Gains, name)]


def gain_default(f: dataclasses.Field) -> Any:
    """The ROS parameter value of a gain's default (float, int, str or list of floats)."""
    return gain_spec(f).default


def gains_of(values: Mapping[str, Any], name: str) -> dict[str, Any]:
    """The gains of strategy ``name`` among the parameter values (``<name>.<gain>`` -> ``gain``)."""
    prefix = name + "."
    return {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)}


def gain_owners(specs: list[Spec]) -> dict[str, str]:
    """Parameter name -> strategy, for the gain parameters ``<strategy>.<gain>``."""
    return {s.name: s.name.split(".", 1)[0] for s in specs if "." in s.name}


def make_strategy(values: Mapping[str, Any]) -> Strategy:
    """The strategy the (validated) parameter values select, with its gains."""
    name = values["strategy"]
    trailers = tuple(values.get("trailers", ()))
    if len(trailers) > 5:
        raise ValueError(f"parameter 'trailers' must be at most 5 lengths (m), got {len(trailers)}")
    return registry.make_strategy(name, values["wheelbase"], gains_of(values, name), trailers=trailers)


def change_summary(changed: set[str], owners: Mapping[str, str]) -> tuple[set[str], set[str], str]:
    """``(own, touched, what)`` of a change: the node's own parameters changed, the strategies
    whose gains changed, and the change as the log names it (``wheelbase, x.*``)."""
    touched = {owners[n] for n in changed if n in owners}
    own = {n for n in changed if n not in owners}
    return own, touched, ", ".join(sorted(own | {f"{s}.*" for s in touched}))


def describe_parameters() -> str:
    """Every parameter of the node with its default and valid range (for ``--help``)."""
    available, unavailable = discover_strategies()
    lines = ["Parameters (--ros-args -p name:=value):"]
    lines += [help_line(s, 40) for s in controller_specs(available, unavailable)[:len(PARAMETERS)]]
    for name, cls in available.items():
        try:
            kind = ReferenceKind(cls(1.0).reference_kind).value + " reference with the default gains"
        except Exception as exc:  # noqa: BLE001
            kind = f"cannot build: {exc}"
        lines.append(f"  strategy {name} ({kind}):")
        lines += ["  " + help_line(s, 38) for s in gain_specs(cls.Gains, name)]
    for name, reason in unavailable.items():
        lines.append(f"  strategy {name}: unavailable ({reason})")
    return "\n".join(lines)


def strategy_params_yaml(name: str, node_name: str = "controller") -> str:
    """The text of ``config/strategies/<name>.yaml``: the strategy and its default gains."""
    from car_common.parameters import valid_text

    cls = registry.strategy_class(name)
    lines = [f"# Strategy {name}: the chapter's default gains ({cls.__module__}).",
             "# Generated from its Gains declarations by 'car params --write'; do not edit.",
             f"# Use: controller --ros-args --params-file config/strategies/{name}.yaml",
             f"{node_name}:", "  ros__parameters:", f"    strategy: {name}"]
    for s in gain_specs(cls.Gains, name):
        lines.append(f"    {s.name}: {json.dumps(s.default)}  # {s.description}; {valid_text(s)}")
    return "\n".join(lines) + "\n"


def strategy_params_files() -> dict[str, str]:
    """File name -> text of every ``config/strategies/`` file, from the gain declarations."""
    return {f"{name}.yaml": strategy_params_yaml(name) for name in registry.BUILTIN_STRATEGIES}


def _yaml_scalar(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def controller_arguments(strategy: str, gains: Mapping[str, Any] | None = None, wheelbase: float = 1.0,
                         mode: str = LOCKSTEP, control_period: float = 0.001, reference_timeout: float = 1.0,
                         use_sim_time: bool = True) -> list[str]:
    """The ``--ros-args`` list (``-p name:=value`` pairs) starting the controller with these values."""
    args = ["-p", f"strategy:={strategy}", "-p", f"wheelbase:={float(wheelbase)!r}", "-p", f"mode:={mode}",
            "-p", f"control_period:={float(control_period)!r}",
            "-p", f"reference_timeout:={float(reference_timeout)!r}",
            "-p", f"use_sim_time:={'true' if use_sim_time else 'false'}"]
    for g, value in (gains or {}).items():
        args += ["-p", f"{strategy}.{g}:={_yaml_scalar(value)}"]
    return args
