"""The parameter files of ``launch/car.launch.py`` (pure, no ROS): ``car run``'s ``--ros-args`` as YAML.

``car run`` starts each node with ``-p name:=value`` pairs (:mod:`car_tools.ros_run`). This module
reads such a list back into values, as ROS reads them (YAML), and writes them as ROS parameter
files, one section per node, so that ``ros2 launch car_like_robot car.launch.py`` starts the nodes
with the very parameters ``car run`` passes:

- ``config/launch/<scenario>.yaml``: the simulator, planner, controller (its own parameters) and
  recorder sections (without the recorder's ``output``: a launch argument);
- ``config/launch/<scenario>_strategy.yaml``: the controller's ``strategy`` and its gains.

``test/test_launch_file.py`` captures what ``car run default`` passes, generates the files with
:func:`launch_files` and fails when the shipped ones differ (``python test/test_launch_file.py
--write`` regenerates them).
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

#: Where the launch file's parameter files live in the source tree (and, installed, in the share folder).
LAUNCH_PARAMS_DIR = Path(__file__).resolve().parents[1] / "config" / "launch"
#: Parameters ``car run`` sets per run, replaced by a launch argument: node -> names.
RUN_SPECIFIC = {"recorder": ("output",)}
#: The order of the sections of a file (the loop's nodes, then the recorder).
NODE_ORDER = ("simulator", "planner", "controller", "recorder")
#: The command that regenerates the files.
WRITE_COMMAND = "python test/test_launch_file.py --write"


class _RosLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading floats as ROS's parameter parser does: ``1e-05`` too (YAML 1.1,
    which PyYAML follows, wants a dot and reads ``1e-05`` as a string)."""


_RosLoader.add_implicit_resolver("tag:yaml.org,2002:float",
                                 re.compile(r"^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[eE][-+]?[0-9]+$"),
                                 list("-+0123456789."))


def ros_value(text: str) -> Any:
    """The value of a ``-p name:=TEXT`` argument, as ROS reads it (YAML: bool, int, float, string, list)."""
    value = yaml.load(text, Loader=_RosLoader)  # noqa: S506 - a SafeLoader subclass
    return "" if value is None else value


def load_params_yaml(text: str) -> Any:
    """A ROS parameter file's YAML, floats read as ROS reads them."""
    return yaml.load(text, Loader=_RosLoader)  # noqa: S506 - a SafeLoader subclass


def parse_ros_args(args: Sequence[str]) -> tuple[dict[str, Any], list[tuple[str, str]]]:
    """``(parameters, remappings)`` of a ``--ros-args`` list of ``-p name:=value`` and
    ``-r from:=to`` pairs; anything else is a ValueError (a launch file would not know it)."""
    params: dict[str, Any] = {}
    remaps: list[tuple[str, str]] = []
    items = list(args)
    if items[:1] == ["--ros-args"]:
        items = items[1:]
    if len(items) % 2:
        raise ValueError(f"--ros-args: an option without its value at the end: {items[-1]!r}")
    for flag, text in zip(items[0::2], items[1::2]):
        name, sep, value = text.partition(":=")
        if not sep or not name:
            raise ValueError(f"--ros-args: {flag} {text!r} is not name:=value")
        if flag in ("-p", "--param"):
            params[name] = ros_value(value)
        elif flag in ("-r", "--remap"):
            remaps.append((name, value))
        else:
            raise ValueError(f"--ros-args: {flag} is neither -p nor -r")
    return params, remaps


def yaml_value(value: Any) -> str:
    """``value`` as ROS parameter YAML that PyYAML and ROS read back as the same type and value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        text = repr(value)
        mantissa, e, exponent = text.partition("e")
        if e and "." not in mantissa:
            text = f"{mantissa}.0e{exponent}"
        return text
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(yaml_value(v) for v in value) + "]"
    raise TypeError(f"not a ROS parameter value: {value!r}")


def strategy_part(controller: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(own, strategy)``: the controller's own parameters, and ``strategy`` with its gains
    (``<strategy>.<gain>``)."""
    name = controller.get("strategy")
    if not name:
        raise ValueError("the controller's parameters name no strategy")
    strategy = {k: v for k, v in controller.items() if k == "strategy" or k.startswith(f"{name}.")}
    own = {k: v for k, v in controller.items() if k not in strategy}
    return own, strategy


def params_yaml(sections: Mapping[str, Mapping[str, Any]], header: Sequence[str] = ()) -> str:
    """A ROS parameter file: ``node: {ros__parameters: {...}}`` per section, in order, after the
    ``header`` comment lines."""
    lines = [f"# {line}" if line else "#" for line in header]
    for node, params in sections.items():
        lines += [f"{node}:", "  ros__parameters:"]
        lines += [f"    {name}: {yaml_value(value)}" for name, value in params.items()]
    return "\n".join(lines) + "\n"


def launch_files(scenario: str, nodes: Mapping[str, Mapping[str, Any]]) -> dict[str, str]:
    """File name -> text of the two parameter files of ``scenario``, from the parameters ``car run``
    passes each node (``nodes``: node -> parameters, as :func:`parse_ros_args` reads them)."""
    missing = [n for n in NODE_ORDER if n not in nodes]
    if missing:
        raise ValueError(f"no parameters for {', '.join(missing)}")
    own, strategy = strategy_part(nodes["controller"])
    order = sorted(nodes, key=lambda n: (NODE_ORDER.index(n) if n in NODE_ORDER else len(NODE_ORDER), n))
    sections = {}
    for node in order:
        kept = own if node == "controller" else nodes[node]
        sections[node] = {k: v for k, v in kept.items() if k not in RUN_SPECIFIC.get(node, ())}
    common = [f"Generated by '{WRITE_COMMAND}' from what 'car run {scenario}' passes",
              "each node; do not edit (test/test_launch_file.py fails when the two differ)."]
    nodes_header = [f"The parameters 'car run {scenario}' starts the nodes with (lockstep, sim time), one section",
                    "per node; the controller's strategy and gains are in "
                    f"{scenario}_strategy.yaml, the bag folder is", "the launch argument bag:=DIR.", *common,
                    "Use: ros2 launch car_like_robot car.launch.py params_file:=<this file>",
                    f"  or one node: simulator --ros-args --params-file config/launch/{scenario}.yaml"]
    strategy_header = [f"The controller's strategy and gains in 'car run {scenario}'.", *common,
                       "Use: ros2 launch car_like_robot car.launch.py strategy_params_file:=<this file>"]
    return {f"{scenario}.yaml": params_yaml(sections, nodes_header),
            f"{scenario}_strategy.yaml": params_yaml({"controller": strategy}, strategy_header)}
