"""Registry of control strategies: name -> class, one module per strategy.

Every module of this package (other than ``base`` and private ``_*`` modules) is a strategy: the
module's name is the strategy's name and its ``STRATEGY`` is the class, so adding a strategy is
adding a module (docs: README, "Adding a strategy"). ``make_strategy(name, wheelbase, gains)``
builds one; unknown names are refused with the list of known ones. Modules are imported on first
use; :func:`register` adds one defined outside the package.
"""
from __future__ import annotations

import importlib
import pkgutil
from typing import Any, Mapping, Sequence

from car_control.strategies.base import Strategy, StrategyOutput  # noqa: F401

_NOT_STRATEGIES = {"base"}

#: strategy name -> module that defines it (the module's ``STRATEGY`` is the class).
_MODULES: dict[str, str] = {
    info.name: f"{__name__}.{info.name}"
    for info in pkgutil.iter_modules(__path__)
    if not info.ispkg and not info.name.startswith("_") and info.name not in _NOT_STRATEGIES
}

#: The strategies this package ships (found in it); ``register`` may add more.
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


def make_strategy(name: str, wheelbase: float, gains: Mapping[str, Any] | None = None,
                  trailers: Sequence[float] = ()) -> Strategy:
    """A fresh strategy ``name`` for a car of ``wheelbase`` (m) towing ``trailers`` (lengths d_i, m;
    empty: no trailer), gains validated."""
    return strategy_class(name)(wheelbase, gains, trailers)
