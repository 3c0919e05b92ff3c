"""Minimal stand-ins of ``launch`` and ``launch_ros`` (no wheel exists here) for test/test_launch_file.py.

Just the classes ``launch/car.launch.py`` uses, inserted into ``sys.modules`` while its
``generate_launch_description()`` runs, and :func:`resolve_launch`, which resolves what it returns
as ``ros2 launch`` would: launch arguments (defaults, given values, choices), substitutions,
conditions, and each node's parameters from its files and dictionaries in order (a later value
replacing an earlier one, as the ``--params-file`` arguments launch_ros passes do).
"""
from __future__ import annotations

import importlib.util
import math
import os
import sys
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from car_tools.launch_params import load_params_yaml, ros_value


class _Sub:
    """A substitution: ``resolve(ctx)`` gives its text."""

    def __init__(self, *parts: Any) -> None:
        self.parts = parts


def _text(value: Any, ctx: "_Context") -> str:
    """A string, a substitution, or a list of them (concatenated), as text."""
    if isinstance(value, str):
        return value
    if isinstance(value, _Sub):
        return value.resolve(ctx)
    if isinstance(value, (list, tuple)):
        return "".join(_text(v, ctx) for v in value)
    raise TypeError(f"not a substitution: {value!r}")


class LaunchConfiguration(_Sub):
    def resolve(self, ctx: "_Context") -> str:
        return ctx.configurations[self.parts[0]]


class PathJoinSubstitution(_Sub):
    def resolve(self, ctx: "_Context") -> str:
        return os.path.join(*[_text(p, ctx) for p in self.parts[0]])


class PythonExpression(_Sub):
    def resolve(self, ctx: "_Context") -> str:
        return str(eval(_text(self.parts[0], ctx), {"math": math}))  # as launch evaluates it


class FindPackageShare(_Sub):
    def resolve(self, ctx: "_Context") -> str:
        return str(ctx.shares[self.parts[0]])


class ParameterValue:
    def __init__(self, value: Any, *, value_type: type | None = None) -> None:
        self.value, self.value_type = value, value_type

    def resolve(self, ctx: "_Context") -> Any:
        text = _text(self.value, ctx)
        if self.value_type is str:
            return text
        value = ros_value(text)
        if self.value_type is not None and type(value) is not self.value_type:
            raise TypeError(f"parameter value {text!r} is not a {self.value_type.__name__}")
        return value


class DeclareLaunchArgument:
    def __init__(self, name: str, *, default_value: Any = None, description: str = "",
                 choices: list[str] | None = None) -> None:
        self.name, self.default_value, self.description, self.choices = name, default_value, description, choices


class IfCondition:
    def __init__(self, predicate: Any) -> None:
        self.predicate = predicate

    def evaluate(self, ctx: "_Context") -> bool:
        text = _text(self.predicate, ctx).lower()
        if text not in ("true", "1", "false", "0"):
            raise ValueError(f"IfCondition: {text!r} is not a boolean")
        return text in ("true", "1")


class Shutdown:
    def __init__(self, *, reason: str = "") -> None:
        self.reason = reason


class Node:
    def __init__(self, *, executable: str, package: str | None = None, name: str | None = None,
                 namespace: str | None = None, parameters: list | None = None, remappings: list | None = None,
                 output: str = "log", condition: IfCondition | None = None, on_exit: Any = None) -> None:
        self.executable, self.package, self.name, self.namespace = executable, package, name, namespace
        self.parameters, self.remappings, self.output = parameters or [], remappings or [], output
        self.condition, self.on_exit = condition, on_exit


class LaunchDescription:
    def __init__(self, entities: list) -> None:
        self.entities = list(entities)


STANDINS = {
    "launch": {"LaunchDescription": LaunchDescription},
    "launch.actions": {"DeclareLaunchArgument": DeclareLaunchArgument, "Shutdown": Shutdown},
    "launch.conditions": {"IfCondition": IfCondition},
    "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration, "PathJoinSubstitution": PathJoinSubstitution,
                             "PythonExpression": PythonExpression},
    "launch_ros": {}, "launch_ros.actions": {"Node": Node},
    "launch_ros.parameter_descriptions": {"ParameterValue": ParameterValue},
    "launch_ros.substitutions": {"FindPackageShare": FindPackageShare},
}


@dataclass
class _Context:
    configurations: dict[str, str]
    shares: dict[str, Path]


@dataclass
class ResolvedNode:
    package: str | None
    executable: str
    name: str | None
    params: dict[str, Any]
    remappings: list[tuple[str, str]]
    on_exit: Any


@dataclass
class LaunchResult:
    arguments: dict[str, DeclareLaunchArgument] = field(default_factory=dict)
    configurations: dict[str, str] = field(default_factory=dict)
    nodes: dict[str, ResolvedNode] = field(default_factory=dict)


def _flatten(params: dict, prefix: str = "") -> dict[str, Any]:
    """Nested parameter mappings as dotted names, as ROS reads a parameter file."""
    flat: dict[str, Any] = {}
    for k, v in params.items():
        flat.update(_flatten(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return flat


def _file_params(path: str, node: str) -> dict[str, Any]:
    """What a parameter file gives ``node``: its ``/**`` section, then its own."""
    data = load_params_yaml(Path(path).read_text(encoding="utf-8")) or {}
    params: dict[str, Any] = {}
    for key in ("/**", node, f"/{node}"):
        params.update(_flatten((data.get(key) or {}).get("ros__parameters") or {}))
    return params


def _node_params(node: Node, ctx: _Context) -> dict[str, Any]:
    """The node's parameters: files and dictionaries in order, a later value replacing an earlier one."""
    params: dict[str, Any] = {}
    for entry in node.parameters:
        if isinstance(entry, dict):
            params.update({k: v.resolve(ctx) if isinstance(v, ParameterValue) else
                           ros_value(_text(v, ctx)) if isinstance(v, _Sub) else v for k, v in entry.items()})
        else:
            params.update(_file_params(_text(entry, ctx), node.name or node.executable))
    return params


def resolve_launch(launch_file: Path, arguments: dict[str, str], shares: dict[str, Path]) -> LaunchResult:
    """``generate_launch_description()`` of ``launch_file`` against the stand-ins, resolved with the
    launch ``arguments`` (name -> text) and package share folders ``shares``."""
    with pytest.MonkeyPatch.context() as mp:
        for module_name, names in STANDINS.items():
            module = types.ModuleType(module_name)
            module.__dict__.update(names)
            mp.setitem(sys.modules, module_name, module)
        spec = importlib.util.spec_from_file_location("car_launch_under_test", launch_file)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        description = module.generate_launch_description()
    assert isinstance(description, LaunchDescription)
    result, ctx = LaunchResult(), _Context({}, shares)
    for entity in description.entities:
        if isinstance(entity, DeclareLaunchArgument):
            result.arguments[entity.name] = entity
            ctx.configurations[entity.name] = _text(entity.default_value, ctx)
    unknown = set(arguments) - set(result.arguments)
    assert not unknown, f"no such launch arguments: {unknown}"
    ctx.configurations.update(arguments)
    for name, argument in result.arguments.items():
        if argument.choices and ctx.configurations[name] not in argument.choices:
            raise ValueError(f"launch argument {name}: {ctx.configurations[name]!r} is not one of {argument.choices}")
    result.configurations = ctx.configurations
    for entity in description.entities:
        if isinstance(entity, Node) and (entity.condition is None or entity.condition.evaluate(ctx)):
            key = entity.name or entity.executable
            assert key not in result.nodes, f"two nodes named {key}"
            remaps = [(_text(a, ctx), _text(b, ctx)) for a, b in entity.remappings]
            result.nodes[key] = ResolvedNode(entity.package, entity.executable, entity.name,
                                             _node_params(entity, ctx), remaps, entity.on_exit)
    return result
