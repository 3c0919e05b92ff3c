"""``car run SCENARIO [--out DIR] [--force] [--set key=value ...] [--headless] [--no-figures]``: run one scenario.

By default the run goes through ROS (simulator, planner, controller and recorder as separate
processes, :func:`car_tools.ros_run.run_ros`); ``--headless`` runs the same closed loop in-process
(:func:`car_tools.headless.run_headless`). Either way the outputs (trajectory.csv, metrics.json,
scenario.yaml, figures) land in ``--out`` (default ``runs/<scenario name>``).

Everything is checked before any work starts: the scenario and every ``--set`` against the schema
(:mod:`car_tools.scenario`), and ``--out`` (:func:`car_tools.outputs.prepare_out_dir`: a folder
holding an earlier run is refused unless ``--force``). A ROS run whose node died still writes what
its bag holds, marked incomplete in metrics.json (``run.complete: false``), and exits with code 1.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
import time
from pathlib import Path

from car_tools.placement import PLACEMENTS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario name (config/scenarios/<name>.yaml) or path to a YAML file")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default runs/<scenario name>)")
    parser.add_argument("--force", action="store_true",
                        help="reuse a non-empty --out: remove the earlier run's outputs (bag/, logs/, "
                             "trajectory.csv, metrics.json, scenario.yaml, diagnostics.csv, *.png) first")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario entry by its dotted key, e.g. strategy.gains.lambda1=3")
    parser.add_argument("--headless", action="store_true", help="run in-process without ROS")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--progress", action="store_true", help="print the sim time as the run goes (headless)")
    ros = parser.add_argument_group("ROS runs")
    ros.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                     help="simulator stepping (default lockstep: deterministic, as fast as the loop allows)")
    ros.add_argument("--domain-id", type=int, default=None,
                     help="ROS_DOMAIN_ID for the run's processes (default: the environment's)")
    ros.add_argument("--domain-check", type=float, default=None, metavar="SECONDS",
                     help="listen this long (wall s) for another simulator on the domain before starting, "
                          "and refuse the run if there is one (default 3: DDS discovery of a running node "
                          "took up to 1.8 s here); 0 skips it, for a domain known to be private. A simulator "
                          "joining during the run always ends it")
    ros.add_argument("--timeout", type=float, default=None,
                     help="give up after this many wall seconds (default max(120, 60 x duration))")
    ros.add_argument("--placement", choices=PLACEMENTS, default="auto",
                     help="auto (default): in lockstep, the loop's processes (simulator, controller, planner) "
                          "share one CPU with SCHED_BATCH and the recorder gets the others; the loop is "
                          "sequential, so this saves a cross-core wake-up per message. none: default "
                          "scheduling. Realtime runs are never placed. Results are identical either way")
    ros.add_argument("--quiet", action="store_true", help="no progress lines")
    ros.add_argument("--live", action="store_true",
                     help="serve the run's topics to Foxglove while it runs (WebSocket; open the connection "
                          "ws://localhost:PORT in the Foxglove app; layout in config/foxglove/)")
    ros.add_argument("--live-port", type=int, default=8765, metavar="PORT", help="port of --live (default 8765)")
    ros.add_argument("--live-host", default="127.0.0.1", metavar="HOST",
                     help="address --live binds to (default 127.0.0.1: this machine only)")


def run(args: argparse.Namespace) -> int:
    from car_tools.metrics import summary_line
    from car_tools.outputs import prepare_out_dir
    from car_tools.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    out_dir = args.out if args.out is not None else Path("runs") / scenario.name
    if not args.headless and importlib.util.find_spec("car_tools.ros_run") is None:
        print("car run: ROS runs are not available yet (car_tools/ros_run.py is missing); use --headless")
        return 2
    _check_ros_options(args)
    prepare_out_dir(out_dir, force=args.force)
    start = time.perf_counter()
    if args.headless:
        from car_tools.headless import run_headless

        result = run_headless(scenario, out_dir, figures=not args.no_figures, progress=args.progress)
        metrics = result.metrics
        print(f"car run: {scenario.name} headless, {result.steps} steps in {result.loop_seconds:.2f} s "
              f"(total {result.total_seconds:.2f} s)")
    else:
        ros_run = importlib.import_module("car_tools.ros_run")
        outcome = ros_run.run_ros(scenario, out_dir, args)
        if isinstance(outcome, int) and outcome != 0:
            return outcome
        metrics = outcome if isinstance(outcome, dict) else _read_metrics(out_dir)
        print(f"car run: {scenario.name} over ROS in {time.perf_counter() - start:.2f} s")
    print(f"car run: outputs in {out_dir}")
    run_info = (metrics or {}).get("run", {})
    if run_info.get("complete") is False:
        print(f"car run: error: the run is incomplete: {run_info.get('incomplete', 'see metrics.json')}",
              file=sys.stderr)
        return 1
    if metrics:
        print(f"  {summary_line(metrics)}")
    return 0


#: Valid ROS_DOMAIN_ID values (Fast DDS on Linux: ports must stay below 65536).
DOMAIN_IDS = range(0, 233)


def _check_ros_options(args: argparse.Namespace) -> None:
    """Refuse ROS options that would only fail once processes run (one line, exit code 2)."""
    if args.domain_id is not None and args.domain_id not in DOMAIN_IDS:
        raise ValueError(f"--domain-id must be in [0, 232], got {args.domain_id}")
    if args.domain_check is not None and not 0 <= args.domain_check <= 60:
        raise ValueError(f"--domain-check must be in [0, 60] s, got {args.domain_check}")
    if args.timeout is not None and not (args.timeout > 0 and args.timeout < float("inf")):
        raise ValueError(f"--timeout must be > 0 s, got {args.timeout}")
    if getattr(args, "live", False):
        _check_live(args)


def _check_live(args: argparse.Namespace) -> None:
    """--live needs a ROS run and a port the server can listen on now."""
    if args.headless:
        raise ValueError("--live serves a ROS run's topics: it cannot be used with --headless")
    if not 1 <= args.live_port <= 65535:
        raise ValueError(f"--live-port must be in [1, 65535], got {args.live_port}")
    from car_bag.live_node import port_problem

    problem = port_problem(args.live_host, args.live_port)
    if problem:
        raise ValueError(f"--live: {problem} (choose another with --live-port)")


def _read_metrics(out_dir: Path) -> dict | None:
    import json

    path = Path(out_dir) / "metrics.json"
    if not path.is_file():
        return None
    return json.loads(path.read_text(encoding="utf-8"))
