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
    if isinstance(value, float):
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


def flatten_message(msg: Any) -> Flat:
    """``msg`` as a :class:`Flat` (see the module docstring for the columns)."""
    flat = Flat()
    _walk(msg, "", flat.row, flat.children, {})
    return flat


def _walk(msg: Any, prefix: str, row: dict[str, Any], children: dict[str, list[dict[str, Any]]],
          index: dict[str, int]) -> None:
    for name, type_name in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        key = prefix + name
        if is_message(value):
            _walk(value, key + ".", row, children, index)
            continue
        if isinstance(value, (str, int, float, bool)) or value is None:
            row[key] = cell(value)
            continue
        if isinstance(value, (bytes, bytearray)) and _element_type(type_name) in _BYTE_TYPES:
            # a scalar byte/octet (DiagnosticStatus.level) as its number, an array as hex
            row[key] = value[0] if type_name in _BYTE_TYPES and len(value) == 1 else bytes(value).hex()
            continue
        items = _items(value)
        if _FIXED.search(type_name):
            for i, item in enumerate(items):
                if is_message(item):
                    _walk(item, f"{key}.{i}.", row, children, index)
                else:
                    row[f"{key}.{i}"] = cell(item)
            continue
        if (items and is_message(items[0])) or ("/" in _element_type(type_name)):
            row[f"{key}.len"] = len(items)
            table = children.setdefault(key, [])
            for i, item in enumerate(items):
                child_index = {**index, f"{key}.index": i}
                child_row: dict[str, Any] = dict(child_index)
                _walk(item, key + ".", child_row, children, child_index)
                table.append(child_row)
            continue
        if items and all(isinstance(v, (bytes, bytearray)) for v in items):
            row[key] = b"".join(items).hex()
        elif _element_type(type_name) in _BYTE_TYPES and all(isinstance(v, int) for v in items):
            row[key] = bytes(items).hex()
        else:
            row[key] = ";".join(str(cell(v)) for v in items)
