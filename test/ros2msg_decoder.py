"""An independent ``ros2msg`` schema parser and CDR decoder, used only by the tests.

It knows nothing of rclpy or of car_bag: it parses the concatenated schema text stored in an
MCAP file (root definition, then ``====`` / ``MSG: pkg/Type`` sections) and decodes little-endian
plain CDR (the ROS 2 default, XCDR1) into nested dicts and lists.
"""
from __future__ import annotations

import re
import struct
from dataclasses import dataclass

PRIMITIVES = {
    "bool": ("?", 1), "byte": ("B", 1), "char": ("B", 1), "int8": ("b", 1), "uint8": ("B", 1),
    "int16": ("h", 2), "uint16": ("H", 2), "int32": ("i", 4), "uint32": ("I", 4),
    "int64": ("q", 8), "uint64": ("Q", 8), "float32": ("f", 4), "float64": ("d", 8),
}
_ARRAY = re.compile(r"^(?P<base>[A-Za-z0-9_/]+)(?:<=\d+)?(?:\[(?P<bound><=)?(?P<size>\d*)\])?$")


@dataclass
class Field:
    name: str
    base: str          # primitive name, "string", or "pkg/Type"
    array: str         # "", "fixed", "sequence"
    size: int = 0


def parse_schema(schema_name: str, text: str) -> tuple[str, dict[str, list[Field]]]:
    """``(root, {pkg/Type: fields})`` from a schema name (``pkg/msg/Type``) and its text."""
    parts = schema_name.split("/")
    root = f"{parts[0]}/{parts[-1]}"
    sections: list[tuple[str, list[str]]] = [(root, [])]
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        line = lines[i]
        if re.fullmatch(r"={80}", line) and i + 1 < len(lines) and lines[i + 1].startswith("MSG: "):
            sections.append((lines[i + 1][5:].strip(), []))
            i += 2
            continue
        sections[-1][1].append(line)
        i += 1
    definitions: dict[str, list[Field]] = {}
    for name, body in sections:
        package = name.split("/")[0]
        fields = []
        for raw in body:
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            tokens = line.split()
            type_token, field_name = tokens[0], tokens[1]
            if "=" in field_name or (len(tokens) > 2 and tokens[2].startswith("=")):
                continue  # a constant
            match = _ARRAY.match(type_token)
            if match is None:
                raise ValueError(f"cannot parse type {type_token!r} in {name}")
            base = match.group("base")
            if base not in PRIMITIVES and base not in ("string", "wstring"):
                base = base if "/" in base else f"{package}/{base}"
            if match.group(0).endswith("]"):
                fixed = match.group("size") and not match.group("bound")
                fields.append(Field(field_name, base, "fixed" if fixed else "sequence",
                                    int(match.group("size") or 0)))
            else:
                fields.append(Field(field_name, base, ""))
        definitions[name] = fields
    return root, definitions


class CdrDecoder:
    def __init__(self, data: bytes):
        if len(data) < 4 or data[1] not in (0x01,):
            raise ValueError(f"not little-endian plain CDR (header {data[:4].hex()})")
        self.data = data
        self.pos = 4

    def align(self, size: int) -> None:
        offset = self.pos - 4
        self.pos += (-offset) % size

    def primitive(self, name: str):
        fmt, size = PRIMITIVES[name]
        self.align(size)
        (value,) = struct.unpack_from("<" + fmt, self.data, self.pos)
        self.pos += size
        return value

    def string(self) -> str:
        length = self.primitive("uint32")
        raw = self.data[self.pos:self.pos + length]
        self.pos += length
        return raw[:-1].decode() if length else ""


def decode(schema_name: str, schema_text: str, data: bytes) -> dict:
    """The message in ``data`` (CDR) as nested dicts, using only the schema text."""
    root, definitions = parse_schema(schema_name, schema_text)
    decoder = CdrDecoder(data)

    def one(base: str):
        if base in PRIMITIVES:
            return decoder.primitive(base)
        if base == "string":
            return decoder.string()
        if base not in definitions:
            raise ValueError(f"schema has no definition of {base}")
        return struct_(base)

    def struct_(name: str) -> dict:
        out = {}
        for f in definitions[name]:
            if f.array == "fixed":
                out[f.name] = [one(f.base) for _ in range(f.size)]
            elif f.array == "sequence":
                count = decoder.primitive("uint32")
                out[f.name] = [one(f.base) for _ in range(count)]
            else:
                out[f.name] = one(f.base)
        return out

    value = struct_(root)
    return value


def message_to_dict(msg) -> dict:
    """An rclpy message as the same nested dict shape ``decode`` returns (for comparisons)."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            out[name] = message_to_dict(value)
        elif isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
            items = value.tolist() if hasattr(value, "tolist") else list(value)
            out[name] = [message_to_dict(v) if hasattr(v, "get_fields_and_field_types") else
                         (v[0] if isinstance(v, bytes) and len(v) == 1 else v) for v in items]
        elif isinstance(value, bytes) and len(value) == 1:
            out[name] = value[0]
        else:
            out[name] = value
    return out
