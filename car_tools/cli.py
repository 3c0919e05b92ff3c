"""``car``: run scenarios (over ROS or headless), reproduce the chapter, benchmark, record and replay.

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and ``run(args) -> int``;
modules are imported only when their subcommand runs, so ``car --help`` is instant.
"""
from __future__ import annotations

import argparse
import importlib
import signal
import sys

#: subcommand -> (module, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("car_tools.run_cmd", "run a scenario end to end (ROS processes by default, or --headless)"),
    "paper": ("car_tools.paper", "run every chapter simulation headless and write a reproduction report"),
    "list": ("car_tools.list_cmd", "list strategies (with gains) and scenarios"),
    "params": ("car_tools.params_cmd", "print, check (--check) or regenerate (--write) config/strategies/ "
               "from the gain declarations"),
    "bench": ("car_tools.bench", "benchmark the lockstep loop, real-time mode and a bare rclpy ping-pong"),
    "report": ("car_tools.report_cmd", "metrics and figures of a run, from its output folder or a bag"),
    "compare": ("car_tools.compare", "one table (errors, convergence, effort, saturation) and figures of runs"),
    "sweep": ("car_tools.sweep", "Monte Carlo of headless runs: strategies x tasks x non-idealities x seeds"),
    "teleop": ("car_tools.teleop", "drive the car from the keyboard: publish cmd_vel (Twist; --stamped: TwistStamped)"),
    "play": ("car_bag.player", "replay a bag onto its topics"),
    "bag": ("car_bag.cli", "inspect, export or recover bags (info | export | recover)"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="car", description=__doc__.splitlines()[0],
        epilog="Run 'car COMMAND --help' for the options of one command.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
    return parser


def _terminate(signum, frame) -> None:
    """SIGTERM as Ctrl-C, so that every command stops the processes it started."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    signal.signal(signal.SIGTERM, _terminate)
    parser = build_parser()
    # Parse only the command name first, then let its module define the rest.
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in SUBCOMMANDS:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
    module_name, help_text = SUBCOMMANDS[argv[0]]
    module = importlib.import_module(module_name)
    sub = argparse.ArgumentParser(prog=f"car {argv[0]}", description=help_text)
    module.add_arguments(sub)
    args = sub.parse_args(argv[1:])
    try:
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
        print(f"car {argv[0]}: interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:
        print(f"car {argv[0]}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
