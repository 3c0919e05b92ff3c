"""``car list``: the registered strategies with their gains, the scenario files, and (``-v``, or
``car list keys``) every scenario key that ``--set`` accepts, with its type, default, valid range and
meaning, from the one schema table (:data:`car_tools.scenario_schema.SCHEMA`) and the curves'
parameter specs (:data:`car_control.curves.CURVES`)."""
from __future__ import annotations

import argparse

from car_common.parameters import valid_text
from car_control.strategies import strategy_class, strategy_names
from car_control.strategies.base import gain_specs
from car_tools.scenario import find_scenario, scenario_names
from car_tools.scenario_schema import REQUIRED, SCHEMA, Key


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("what", nargs="?", choices=("all", "strategies", "scenarios", "keys"),
                        default="all", help="what to list (keys: every scenario key --set accepts)")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="show every gain with its range, and the scenario keys")


def run(args: argparse.Namespace) -> int:
    if args.what in ("all", "strategies"):
        print("strategies:")
        for name in strategy_names():
            try:
                cls = strategy_class(name)
            except Exception as exc:  # noqa: BLE001 - list what is broken rather than crash
                print(f"  {name:34s} (unavailable: {exc})")
                continue
            doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
            print(f"  {name:34s} {doc}")
            if args.verbose:
                for s in gain_specs(cls.Gains, name):
                    print(f"      {s.name} = {s.default!r}  ({valid_text(s)}) {s.description}")
    if args.what in ("all", "scenarios"):
        import yaml
        print("scenarios:")
        for name in scenario_names():
            with open(find_scenario(name), encoding="utf-8") as fh:
                desc = (yaml.safe_load(fh) or {}).get("description", "")
            print(f"  {name:34s} {desc}")
    if args.what == "keys" or (args.what == "all" and args.verbose):
        print(format_keys())
    return 0


#: Scenario key kinds as ``--set`` reads them.
_TYPE_TEXT = {"number": "float", "integer": "int", "string": "str", "choice": "choice", "vector": "list"}


def _type_text(key: Key) -> str:
    if key.kind == "vector":
        return f"list[{key.length}..{key.max_length}]" if key.max_length else f"list[{key.length}]"
    return _TYPE_TEXT.get(key.kind, key.kind)


def _default_text(key: Key) -> str:
    if isinstance(key.default, str) and key.default == REQUIRED:
        return "required"
    if key.default is None:
        return "-"
    return "''" if key.default == "" else repr(key.default)


def _valid_text(key: Key) -> str:
    """The schema's valid text; for a choice whose text does not name them (a model, curve or
    strategy name), followed by the names."""
    if key.kind != "choice":
        return key.valid
    try:
        names = list(key.choices())
    except Exception:  # noqa: BLE001 - a registry that fails to load: list the key without its names
        return key.valid
    if not names or all(n in key.valid for n in names):
        return key.valid
    return f"{key.valid}: {', '.join(names)}"


def key_rows() -> list[tuple[str, str, str, str, str]]:
    """(dotted key, type, default, valid range, meaning) of every key ``--set`` accepts: the schema's
    (mappings left out: their leaves are listed), then each curve's ``reference.params.<name>``."""
    from car_control.curves import CURVES

    rows = [(k, _type_text(key), _default_text(key), _valid_text(key), key.doc)
            for k, key in SCHEMA.items() if key.kind not in ("mapping", "params", "gains")]
    for name in sorted(CURVES):
        for param, (default, _, valid) in CURVES[name].spec.items():
            rows.append((f"reference.params.{param}", "float", repr(float(default)), valid,
                         f"parameter of curve {name} (reference.curve={name})"))
    return rows


def format_keys() -> str:
    """The table ``car list keys`` prints: one line per key, ``--set KEY=VALUE`` syntax first."""
    lines = ["scenario keys (car run SCENARIO --set KEY=VALUE; a list as --set initial_state=[0,1,0,0];",
             "  gains: strategy.gains.<gain>, listed per strategy by car list -v):",
             f"  {'KEY':40s} {'TYPE':8s} {'DEFAULT':12s} VALID; MEANING"]
    for key, kind, default, valid, doc in key_rows():
        lines.append(f"  {key:40s} {kind:8s} {default:12s} {valid}; {doc}")
    return "\n".join(lines)
