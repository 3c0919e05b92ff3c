"""``car params``: the strategies' ROS parameter files ``config/strategies/<name>.yaml``, generated
from their gain declarations (:func:`car_control.strategies.base.gain`).

- ``car params``: print every file as it would be generated;
- ``car params --check``: exit 1 (listing them) when a committed file differs from its generated text;
- ``car params --write``: (re)write the files (after adding a strategy or changing a gain's default,
  documentation or range).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from car_control.nodes.controller_params import STRATEGY_PARAMS_DIR, strategy_params_files


def add_arguments(parser: argparse.ArgumentParser) -> None:
    action = parser.add_mutually_exclusive_group()
    action.add_argument("--write", action="store_true", help="(re)write the files")
    action.add_argument("--check", action="store_true", help="exit 1 when a file is not the generated one")
    parser.add_argument("--dir", type=Path, default=STRATEGY_PARAMS_DIR,
                        help="folder of the files (default: the package's config/strategies)")


def stale_files(folder: Path) -> list[str]:
    """Names of the files in ``folder`` that are missing or differ from their generated text, and
    of the ``.yaml`` files no registered strategy generates."""
    expected = strategy_params_files()
    stale = [name for name, text in expected.items()
             if not (folder / name).is_file() or (folder / name).read_text(encoding="utf-8") != text]
    extra = sorted(p.name for p in folder.glob("*.yaml") if p.name not in expected)
    return stale + extra


def write_files(folder: Path) -> list[Path]:
    """Write every generated file into ``folder``; returns the paths written."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in strategy_params_files().items():
        path = folder / name
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return paths


def run(args: argparse.Namespace) -> int:
    if args.write:
        for path in write_files(args.dir):
            print(f"wrote {path}")
        return 0
    if args.check:
        stale = stale_files(args.dir)
        if stale:
            print(f"out of date in {args.dir}: {', '.join(stale)} (run 'car params --write')")
            return 1
        print(f"{args.dir}: every file is current")
        return 0
    for name, text in strategy_params_files().items():
        print(f"--- {name}\n{text}", end="")
    return 0
