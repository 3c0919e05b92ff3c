"""The parameter vocabulary of every node and strategy gain (pure, no ROS).

One :class:`Spec` declares a parameter: its name, type, default, unit, description and valid range
(``minimum`` / ``maximum`` with their exclusivity, ``nonzero``, ``choices``, ``length``, special
values ``also`` allowed beside the range). From these fields alone come

- the check: :func:`validate` (the value in the spec's type, or ``ValueError``),
- the valid-range text: :func:`valid_text` (e.g. ``"-1 or >= 0 s"``, ``"in (0, pi/2) rad"``),
- the ``--help`` line: :func:`help_line`,
- and, in :mod:`car_common.ros.params`, the ROS ``ParameterDescriptor``.

A custom check (``check``, returning ``""`` or what is wrong) is kept only where no range describes
the value (a regular expression, a registered name), its text (``check_text``) beside it in the
same declaration. Refusals name the parameter and its valid range:
``parameter 'wheelbase' must be finite, > 0 m, got -1.0``.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import Any, Callable, Sequence

FLOAT, INT, BOOL, STR, FLOAT_LIST, STR_LIST = "float", "int", "bool", "str", "float_list", "str_list"
TYPES = (FLOAT, INT, BOOL, STR, FLOAT_LIST, STR_LIST)


@dataclass(frozen=True)
class Spec:
    """The declaration of one parameter; every derived text and check reads only these fields."""

    name: str
    default: Any
    description: str                     # what it is (with the chapter's symbol and equation)
    unit: str = ""                       # SI unit of the value (of each element of a list)
    type: str = ""                       # one of TYPES; "" = inferred from ``default``
    minimum: float = -math.inf
    maximum: float = math.inf
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    nonzero: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None            # lists: exact number of elements
    nonempty: bool = False               # strings and lists: at least one character / element
    also: tuple[float, ...] = ()         # special values allowed beside the range (e.g. -1: "profile default")
    check: Callable[[Any], str] | None = None   # custom check: "" when fine, else what is wrong
    check_text: str = ""                 # the custom check's valid range, as text
    read_only: bool = True               # run-time changes refused
    optional: bool = False               # None (unset) allowed

    @property
    def kind(self) -> str:
        return self.type or infer_type(self.default)


def infer_type(default: Any) -> str:
    """The type a default value declares."""
    if isinstance(default, bool):
        return BOOL
    if isinstance(default, numbers.Integral):
        return INT
    if isinstance(default, numbers.Real):
        return FLOAT
    if isinstance(default, (list, tuple)):
        return STR_LIST if default and isinstance(default[0], str) else FLOAT_LIST
    return STR


def number_text(x: float, integer: bool = False) -> str:
    """A bound as it reads in the chapter: ``pi/2``, ``1e-5``, ``0.05``, ``1e3`` (``1000`` for an
    integer)."""
    for value, text in ((math.pi / 2, "pi/2"), (math.pi, "pi"), (2 * math.pi, "2 pi")):
        if x == value:
            return text
    if integer and x == int(x):
        return str(int(x))
    if abs(x) >= 1e3 and math.log10(abs(x)).is_integer():
        return ("-" if x < 0 else "") + f"1e{int(math.log10(abs(x)))}"
    text = f"{x:g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}e{int(exponent)}"
    return text


def _range_text(s: Spec, integer: bool = False) -> str:
    lo, hi = s.minimum, s.maximum
    if lo > -math.inf and hi < math.inf:
        text = ("(" if s.exclusive_minimum else "[") + f"{number_text(lo, integer)}, {number_text(hi, integer)}" + \
               (")" if s.exclusive_maximum else "]")
        text = "in " + text
    elif lo > -math.inf:
        text = (">" if s.exclusive_minimum else ">=") + f" {number_text(lo, integer)}"
    elif hi < math.inf:
        text = ("<" if s.exclusive_maximum else "<=") + f" {number_text(hi, integer)}"
    else:
        text = ""
    if s.nonzero:
        text = (text + ", " if text else "") + "nonzero"
    return text


def _number_text(s: Spec, integer: bool) -> str:
    """The range of one number: ``an integer in [1, 1000]``, ``finite, > 0 m``, ``-1 or >= 0 s``."""
    rng = _range_text(s, integer)
    if integer:
        text = "an integer" + (" " + rng if rng else "")
    elif rng.startswith("in "):
        text = rng                       # two finite bounds: finite implied
    else:
        text = "finite" + (", " + rng if rng else "")
    if s.unit:
        text += f" {s.unit}"
    if s.also:
        text = " or ".join(number_text(v) for v in s.also) + " or " + text
    return text


def valid_text(s: Spec) -> str:
    """The valid range of ``s`` as text, from its fields alone."""
    kind = s.kind
    if s.choices:
        text = "one of " + ", ".join(s.choices)
    elif kind in (FLOAT, INT):
        text = _number_text(s, kind == INT)
    elif kind == FLOAT_LIST:
        size = f"{s.length} " if s.length else ""
        text = ("a non-empty list" if s.nonempty else "a list") + f" of {size}numbers, each {_number_text(s, False)}"
    elif kind == STR_LIST:
        text = ("a non-empty list" if s.nonempty else "a list") + " of non-empty strings"
    elif kind == BOOL:
        text = "true or false"
    else:
        text = "a non-empty string" if s.nonempty else "a string"
    if s.check_text:
        text = s.check_text if kind == STR and not s.choices and not s.nonempty else f"{text}, {s.check_text}"
    if s.optional:
        text += " (or unset)"
    return text


def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _number_ok(s: Spec, x: float) -> bool:
    if x in s.also:
        return True
    if not math.isfinite(x):
        return False
    if x < s.minimum or (s.exclusive_minimum and x == s.minimum):
        return False
    if x > s.maximum or (s.exclusive_maximum and x == s.maximum):
        return False
    return not (s.nonzero and x == 0)


def validate(s: Spec, value: Any, label: str | None = None) -> Any:
    """``value`` in the type of ``s`` (an int where a float is expected becomes a float, an
    integral float where an int is expected an int, a sequence a list), or ``ValueError`` naming
    the parameter (``label``, default ``parameter '<name>'``) and its valid range."""
    label = label or f"parameter '{s.name}'"

    def refuse(what: str = "") -> ValueError:
        return ValueError(f"{label} must be {what or valid_text(s)}, got {value!r}")

    kind = s.kind
    if value is None and s.optional:
        return None
    if kind in (FLOAT, INT):
        if not _is_number(value):
            raise refuse(f"a number ({valid_text(s)})")
        number = float(value)
        if kind == INT:
            if not (math.isfinite(number) and number == int(number)):
                raise refuse()
            out: Any = int(number)
        else:
            out = number
        if not _number_ok(s, number):
            raise refuse()
    elif kind == FLOAT_LIST:
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or not hasattr(value, "__iter__"):
            raise refuse()
        items = list(value)
        if (s.length is not None and len(items) != s.length) or (s.nonempty and not items):
            raise refuse()
        if not all(_is_number(v) and _number_ok(s, float(v)) for v in items):
            raise refuse()
        out = [float(v) for v in items]
    elif kind == STR_LIST:
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise refuse()
        out = list(value)
        if (s.nonempty and not out) or not all(isinstance(v, str) and v.strip() for v in out):
            raise refuse()
    elif kind == BOOL:
        if not isinstance(value, bool):
            raise refuse()
        out = value
    else:
        if not isinstance(value, str) or (s.nonempty and not value) or (s.choices and value not in s.choices):
            raise refuse()
        out = value
    if s.check is not None:
        problem = s.check(out)
        if problem:
            raise ValueError(f"{label} must be {valid_text(s)}, got {value!r} ({problem})")
    return out


def problem(s: Spec, value: Any, label: str | None = None) -> str:
    """``""`` when ``value`` is valid for ``s``, else the refusal message."""
    try:
        validate(s, value, label)
    except ValueError as exc:
        return str(exc)
    return ""


def validate_all(specs: Sequence[Spec], values: dict[str, Any]) -> dict[str, Any]:
    """Every value of ``values`` named by ``specs`` (defaults for those missing), validated."""
    return {s.name: validate(s, values.get(s.name, s.default)) for s in specs}


def sentence(s: Spec) -> str:
    """The description of ``s`` as a sentence (ending with a full stop)."""
    text = s.description.strip()
    return text if not text or text.endswith(".") else text + "."


def help_line(s: Spec, width: int = 24) -> str:
    """The ``--help`` line of ``s``: name, default, description, valid range."""
    return f"  {s.name:{width}s} default {s.default!r}: {sentence(s)} Valid: {valid_text(s)}."


def help_lines(specs: Sequence[Spec], width: int = 24) -> list[str]:
    return [help_line(s, width) for s in specs]


def renamed(s: Spec, name: str, **changes: Any) -> Spec:
    """``s`` under another name (a gain ``k`` of strategy ``x`` is the parameter ``x.k``)."""
    return dataclasses.replace(s, name=name, **changes)
