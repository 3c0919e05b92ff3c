"""Registry of control strategies: name -> class, one module per strategy.

``make_strategy(name, wheelbase, gains)`` builds one; unknown names are refused with the list of
known ones. Modules are imported on first use.
"""
from __future__ import annotations

import importlib
from typing import Any, Mapping

from car_control.strategies.base import Strategy, StrategyOutput  # noqa: F401

#: strategy name -> module that defines it (the module's ``STRATEGY`` is the class).
_MODULES: dict[str, str] = {
    "approximate_linearization": "car_control.strategies.approximate_linearization",
    "static_feedback_linearization": "car_control.strategies.static_feedback_linearization",
    "dynamic_feedback_linearization": "car_control.strategies.dynamic_feedback_linearization",
    "input_scaling_path_following": "car_control.strategies.input_scaling_path_following",
    "smooth_time_varying": "car_control.strategies.smooth_time_varying",
    "nonsmooth_time_varying": "car_control.strategies.nonsmooth_time_varying",
}


#: The strategies this package ships (the chapter's six families); ``register`` may add more.
BUILTIN_STRATEGIES: tuple[str, ...] = tuple(sorted(_MODULES))


def register(name: str, module: str) -> None:
    """Add a strategy defined outside this package (its module must define ``STRATEGY``)."""
    _MODULES[name] = module


def strategy_names() -> list[str]:
    """All known strategy names, sorted."""
    return sorted(_MODULES)


def strategy_class(name: str) -> type[Strategy]:
    """The class registered as ``name``."""
    if name not in _MODULES:
        raise ValueError(f"unknown strategy {name!r}; known strategies: {', '.join(strategy_names())}")
    cls = importlib.import_module(_MODULES[name]).STRATEGY
    if cls.name != name:
        raise RuntimeError(f"module {_MODULES[name]} registers {cls.name!r}, expected {name!r}")
    return cls


def make_strategy(name: str, wheelbase: float, gains: Mapping[str, Any] | None = None) -> Strategy:
    """A fresh strategy ``name`` for a car of ``wheelbase`` (m), gains validated."""
    return strategy_class(name)(wheelbase, gains)
