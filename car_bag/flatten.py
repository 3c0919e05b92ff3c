"""Messages as flat CSV rows for ``car bag export --csv`` (pure: works on any rosidl message object).

How a field becomes columns (names are the field path, dotted):

- a nested message: its fields, ``pose.pose.position.x``;
- a fixed-size array (``double[36]``, ``Point[3]``): one column per element, ``pose.covariance.0`` ...
  ``pose.covariance.35`` (``name.<i>.<field>`` for messages);
- a variable-length array of numbers, bools or strings (``sequence<double>``, ``string[]``): one
  cell, the elements joined by ``;`` (``velocity`` = ``3.0;-2.0``; empty for an empty array);
  ``uint8``/``octet``/``char`` arrays (``byte[]`` data) as one hex string (a single ``octet``
  field, ``DiagnosticStatus.level``, as its number);
- a variable-length array of messages (``MarkerArray.markers``, ``Path.poses``,
  ``DiagnosticArray.status``): a column ``<field>.len`` (its length) in the row, and one row per
  element in a table of its own (:class:`Flat` ``children``, keyed by the field path, e.g.
  ``markers`` and, for the markers' own points, ``markers.points``) whose first columns are the
  parent message's ``log_time_ns`` (added by the exporter) and the element's index
  ``<field>.index`` (one per level: ``markers.index``, ``markers.points.index``).

Floats are written as their shortest exact repr (``nan``/``inf`` as such), integers as integers.
"""
from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field
from typing import Any

#: A fixed-size array type: ``double[36]``, ``geometry_msgs/Point[3]``.
_FIXED = re.compile(r"\[(\d+)\]$")
#: Element types written as one hex string.
_BYTE_TYPES = ("uint8", "octet", "byte", "char")


@dataclass
class Flat:
    """One message flattened: its ``row`` (column -> cell) and the rows of its message arrays by
    field path (``children["markers"]`` is a list of rows, index columns first)."""

    row: dict[str, Any] = field(default_factory=dict)
    children: dict[str, list[dict[str, Any]]] = field(default_factory=dict)


def is_message(value: Any) -> bool:
    return hasattr(value, "get_fields_and_field_types")


def cell(value: Any) -> Any:
    """A scalar as a CSV cell: floats as their shortest exact repr, bytes as hex."""
    if type(value) is float:
        return repr(value)
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).hex()
    if hasattr(value, "item") and not isinstance(value, (str, int)):  # numpy scalar
        return cell(value.item())
    return value


def _items(value: Any) -> list[Any]:
    return value.tolist() if hasattr(value, "tolist") else list(value)


def _element_type(type_name: str) -> str:
    if type_name.startswith("sequence<"):
        return type_name[len("sequence<"):].split(",")[0].rstrip(">").strip()
    return type_name.split("[")[0]


def _category(type_name: str) -> str:
    """How a field of this rosidl type is flattened (see the module docstring)."""
    element = _element_type(type_name)
    if _FIXED.search(type_name):
        return "fixed_msg" if "/" in element else "fixed"
    if type_name.startswith("sequence<") or "[" in type_name:
        if "/" in element:
            return "seq_msg"
        return "seq_bytes" if element in _BYTE_TYPES else "seq"
    if "/" in type_name:
        return "msg"
    return "byte" if type_name in _BYTE_TYPES else "scalar"


@functools.lru_cache(maxsize=None)
def _plan(cls: type) -> tuple[tuple[str, str], ...]:
    """(field, category) of a message class, in field order (computed once per class)."""
    return tuple((name, _category(type_name)) for name, type_name in cls.get_fields_and_field_types().items())


@functools.lru_cache(maxsize=4096)
def _indexed(key: str, n: int) -> tuple[str, ...]:
    return tuple(f"{key}.{i}" for i in range(n))


def flatten_message(msg: Any) -> Flat:
    """``msg`` as a :class:`Flat` (see the module docstring for the columns)."""
    flat = Flat()
    _walk(msg, "", flat.row, flat.children, {})
    return flat


def _walk(msg: Any, prefix: str, row: dict[str, Any], children: dict[str, list[dict[str, Any]]],
          index: dict[str, int]) -> None:
    for name, category in _plan(type(msg)):
        value = getattr(msg, name)
        key = prefix + name
        if category == "scalar":
            row[key] = repr(value) if type(value) is float else cell(value)
        elif category == "msg":
            _walk(value, key + ".", row, children, index)
        elif category == "fixed":
            row.update(zip(_indexed(key, len(value)), [repr(v) if type(v) is float else cell(v)
                                                       for v in _items(value)]))
        elif category == "seq":
            row[key] = ";".join([repr(v) if type(v) is float else str(cell(v)) for v in _items(value)])
        elif category in ("byte", "seq_bytes"):
            # a scalar byte/octet (DiagnosticStatus.level) as its number, an array as hex
            row[key] = _bytes_cell(value, scalar=category == "byte")
        elif category == "fixed_msg":
            for i, item in enumerate(value):
                _walk(item, f"{key}.{i}.", row, children, index)
        else:  # seq_msg: a table of its own, one row per element
            items = list(value)
            row[f"{key}.len"] = len(items)
            table = children.setdefault(key, [])
            for i, item in enumerate(items):
                child_index = {**index, f"{key}.index": i}
                child_row: dict[str, Any] = dict(child_index)
                _walk(item, key + ".", child_row, children, child_index)
                table.append(child_row)


def _bytes_cell(value: Any, scalar: bool) -> Any:
    if isinstance(value, (bytes, bytearray)):
        return value[0] if scalar and len(value) == 1 else bytes(value).hex()
    if isinstance(value, (int, str)):
        return value
    items = _items(value)
    if items and all(isinstance(v, str) for v in items):  # char[] as text
        return "".join(items)
    if items and all(isinstance(v, (bytes, bytearray)) for v in items):
        return b"".join(items).hex()
    return bytes(int(v) & 0xFF for v in items).hex()
