"""The import rule of the layers (docs/design.md, "Layers"), checked on the source.

- ``car_common``: the neutral layer (contract, codecs, parameters, start-up, loops; pure helpers).
  It imports no other project package.
- ``car_sim`` (the world) and ``car_control`` (the decisions) import ``car_common`` only: never each
  other, never ``car_bag`` or ``car_tools``.
- ``car_bag`` (record and replay) imports ``car_common`` only.
- ``car_tools`` (the ``car`` command) may import everything.
- Pure modules never reach ROS, directly or through the project modules they import: ROS lives in
  ``car_common/ros/``, in ``*/nodes/``, in ``car_bag`` (rclpy's serialization) and in the ``car``
  subcommands that start processes.

Imports inside functions count: a lazy import still loads the package into the process.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("car_common", "car_bag", "car_sim", "car_control", "car_tools")
ALLOWED = {
    "car_common": {"car_common"},
    "car_bag": {"car_common", "car_bag"},
    "car_sim": {"car_common", "car_sim"},
    "car_control": {"car_common", "car_control"},
    "car_tools": set(PACKAGES),
}
#: Top-level names of ROS: rclpy, its C extensions and message packages.
ROS_ROOTS = {"rclpy", "rosidl_runtime_py", "rosidl_parser", "rcl_interfaces", "builtin_interfaces", "std_msgs",
             "nav_msgs", "sensor_msgs", "geometry_msgs", "diagnostic_msgs", "rosgraph_msgs", "trajectory_msgs",
             "visualization_msgs", "tf2_msgs", "action_msgs", "unique_identifier_msgs"}
#: Modules that are the ROS side by their job (prefix match on the dotted name).
ROS_MODULES = ("car_common.ros", "car_sim.nodes", "car_control.nodes", "car_bag",
               # the car subcommands that start ROS processes or talk to them, or read bags (rclpy's deserialization)
               "car_tools.cli", "car_tools.ros_run", "car_tools.node_args", "car_tools.run_cmd", "car_tools.processes",
               "car_tools.bench",
               "car_tools.loop_bench", "car_tools.report_cmd", "car_tools.teleop")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path) -> set[str]:
    """Every module ``path`` imports, anywhere in the file (absolute dotted names)."""
    tree = ast.parse(path.read_text(), str(path))
    here = module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)  # `from pkg import module`
    return found


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


MODULES = project_modules()
IMPORTS = {name: imports_of(path) for name, path in MODULES.items()}


def is_ros_module(name: str) -> bool:
    return any(name == m or name.startswith(m + ".") for m in ROS_MODULES)


def reaches_ros(name: str, seen: set[str] | None = None) -> list[str]:
    """The import chain from ``name`` to a ROS package, or [] when there is none."""
    seen = set() if seen is None else seen
    seen.add(name)
    for imported in sorted(IMPORTS.get(name, ())):
        if imported.split(".")[0] in ROS_ROOTS:
            return [name, imported]
        if imported in MODULES and imported not in seen:
            chain = reaches_ros(imported, seen)
            if chain:
                return [name] + chain
    return []


def test_the_walker_sees_imports():
    # guards the checks below against passing vacuously (e.g. a walker that finds nothing)
    assert len(MODULES) > 50
    assert "rclpy" in IMPORTS["car_common.ros.startup"]
    assert reaches_ros("car_sim.nodes.simulator_node")
    assert "car_common.bounds" in IMPORTS["car_sim.vehicle"]


@pytest.mark.parametrize("name", sorted(MODULES))
def test_layers_import_only_what_they_may(name):
    layer = name.split(".")[0]
    breaches = sorted(i for i in IMPORTS[name] if i.split(".")[0] in PACKAGES and i.split(".")[0] not in ALLOWED[layer])
    assert not breaches, f"{name} ({layer}) may import only {sorted(ALLOWED[layer])}, imports {breaches}"


@pytest.mark.parametrize("name", sorted(n for n in MODULES if not is_ros_module(n)))
def test_pure_modules_never_reach_ros(name):
    chain = reaches_ros(name)
    assert not chain, f"pure module {name} reaches ROS: {' -> '.join(chain)}"


#: rclpy internals (no public API); only car_common.ros.rclpy_private may touch them, behind its
#: version check.
PRIVATE_RCLPY = {"_callback_type", "_time_source", "_parameter_overrides", "_clock_sub", "take_message",
                 "implementation_singleton", "rclpy_implementation"}


def private_rclpy_uses(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), str(path))
    uses = []
    for node in ast.walk(tree):
        name = node.attr if isinstance(node, ast.Attribute) else node.value if isinstance(node, ast.Constant) else None
        if isinstance(node, ast.ImportFrom) and node.module and "implementation_singleton" in node.module:
            name = "implementation_singleton"
        if name in PRIVATE_RCLPY:
            uses.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name}")
    return uses


def test_private_rclpy_access_lives_in_one_module():
    assert private_rclpy_uses(MODULES["car_common.ros.rclpy_private"])  # the check sees them there
    uses = [u for name, path in MODULES.items() if name != "car_common.ros.rclpy_private"
            for u in private_rclpy_uses(path)]
    assert not uses, "private rclpy access outside car_common/ros/rclpy_private.py:\n" + "\n".join(uses)
