"""Message definitions and type hashes for the MCAP ``ros2`` profile (no rclpy needed).

The schema of a channel is the type's ``.msg`` text followed by the text of every message it
depends on, each once, depth first in sorted order, each introduced by an 80-character ``=`` line
and ``MSG: pkg/Type`` -- the layout rosbag2_storage_mcap writes (``ros2msg`` encoding). The type
hash is the ``RIHS01_...`` string that rosidl puts in ``<share>/<pkg>/msg/<Type>.json``.
"""
from __future__ import annotations

import functools
import importlib
import json
import os
import re
import sys
from pathlib import Path

#: the line that separates the definitions of dependencies
DELIMITER = "=" * 80
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring"})
# The first token of a line is a field (or constant) type; comments start with '#'.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg|srv|action)/)?([a-zA-Z][a-zA-Z0-9_]*)$")


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> ``(pkg, 'msg', Type)``; ValueError otherwise."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise ValueError(f"type name {type_name!r} is not of the form pkg/msg/Type or pkg/Type")
    return match.group(1), match.group(2) or "msg", match.group(3)


def full_type_name(type_name: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type`` (the form rosbag2 stores as schema and topic type)."""
    package, interface, name = split_type_name(type_name)
    return f"{package}/{interface}/{name}"


def message_class(type_name: str):
    """The Python class of a message type, e.g. ``nav_msgs/msg/Odometry`` -> ``Odometry``."""
    package, interface, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f"{package}.{interface}")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"message type {type_name!r} is not installed ({exc})") from None


def _share_dirs(package: str) -> list[Path]:
    dirs: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory(package)))
    except Exception:  # not on the ament index: fall back to the prefixes we know
        pass
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in [*prefixes, sys.prefix]:
        candidate = Path(prefix) / "share" / package
        if candidate not in dirs:
            dirs.append(candidate)
    return dirs


def _interface_file(type_name: str, suffix: str) -> Path:
    package, interface, name = split_type_name(type_name)
    for share in _share_dirs(package):
        path = share / interface / f"{name}{suffix}"
        if path.is_file():
            return path
    raise ValueError(f"no {suffix} file for {type_name!r} in the share directories of {package!r}")


@functools.lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    """The ``.msg`` file of one type, as installed."""
    return _interface_file(type_name, ".msg").read_text()


def dependencies(text: str, package: str) -> list[str]:
    """Message types a ``.msg`` text refers to (``pkg/Type``), sorted, primitives excluded."""
    found: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(found)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The full ``ros2msg`` schema text of ``type_name``: its .msg plus each dependency once."""
    seen: set[str] = set()

    def expand(name: str, depth: int) -> str:
        if depth > 50:
            raise ValueError(f"message definition of {type_name!r} nests deeper than 50 levels")
        package = split_type_name(name)[0]
        text = msg_text(name)
        parts = [text]
        for dep in dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                parts.append(f"\n{DELIMITER}\nMSG: {dep}\n")
                parts.append(expand(dep, depth + 1))
        return "".join(parts)

    return expand(type_name, 0)


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The ``RIHS01_<sha256>`` hash of a type, read from its rosidl ``.json`` type description."""
    full = full_type_name(type_name)
    try:
        data = json.loads(_interface_file(full, ".json").read_text())
    except ValueError:
        return ""
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""
