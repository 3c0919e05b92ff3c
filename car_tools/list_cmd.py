"""``car list``: the registered strategies with their gains, the scenario files, and (``-v``) every
scenario key that ``--set`` accepts (from the one schema table, :data:`car_tools.scenario.SCHEMA`)."""
from __future__ import annotations

import argparse

from car_common.parameters import valid_text
from car_control.strategies import strategy_class, strategy_names
from car_control.strategies.base import gain_specs
from car_tools.scenario import find_scenario, scenario_names
from car_tools.scenario_schema import settable_keys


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
        print("scenario keys (--set KEY=VALUE; gains: strategy.gains.<gain> as listed above):")
        for key, valid, doc in settable_keys():
            print(f"  {key:42s} {valid}  {doc}")
    return 0
