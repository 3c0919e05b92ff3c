"""``car run`` over ROS: every node a separate process, sim time, lockstep by default.

Order: recorder, visualizer, planner, controller, then the simulator, which waits
(``wait_for_subscribers``) until the controller, the recorder and the visualizer listen to its
state topics and the controller publishes ``drive_cmd`` (no step waits for the visualizer); the
controller holds its first answer until the latched reference has arrived. The run ends when the
simulator exits at the scenario's duration; then the controller and planner are stopped, then the
visualizer (it draws the last state) and the recorder last (SIGINT), which closes the bag. The
outputs of design.md, "Runs", are then written from the bag, so a ROS run's files describe what
went over the wire. Ctrl-C stops every process (no orphans).

In lockstep the processes are placed (``--placement auto``, :mod:`car_tools.placement`): the
loop's three on one CPU with ``SCHED_BATCH``, the recorder on the others. The numbers of a run
do not depend on it; its speed does.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Mapping

from car_common import contract
from car_control.nodes.reference_wire import REFERENCE_WIRE
from car_tools.node_args import _p, controller_args, planner_args, simulator_args, visualizer_args  # noqa: F401
from car_tools.placement import describe as describe_placement
from car_tools.placement import plan as plan_placement
from car_tools.processes import ProcessGroup, ros_environment
from car_tools.ros_graph import DISCOVERY_S, GRAPH_CHECK_S, other_simulator, refusal, second_simulator
from car_tools.scenario import Scenario

#: What the recorder keeps: the world's and the decisions' topics, and every reference topic of the
#: table of kinds (what the planner publishes for each kind, car_control.nodes.reference_wire).
RECORDED_TOPICS = [contract.ODOM, contract.JOINT_STATES, contract.DRIVE_CMD, contract.CLOCK, contract.DIAGNOSTICS,
                   *[topic for wire in REFERENCE_WIRE.values() for topic, _ in wire.publishes],
                   contract.CMD_VEL, contract.INITIAL_POSE,
                   contract.MARKERS, contract.BASE_TRANSFORM, contract.DRIVEN_PATH]
#: The visualizer (markers, transform, driven path): off the loop, no step waits for it.
#: ``wait_for_subscribers`` of the simulator: controller, recorder and visualizer on odom, joint_states
#: and /clock (planner, recorder, controller), simulator, recorder and visualizer on drive_cmd.
WAIT_FOR_SUBSCRIBERS = 3


def _progress(clock_ns: int | None, total: float, started: float) -> str:
    if clock_ns is None:
        return "waiting for the simulator..."
    t = clock_ns * 1e-9
    wall = time.monotonic() - started
    speed = t / wall if wall > 0 else 0
    return f"sim time {t:7.2f} / {total:.2f} s  ({100 * t / total:5.1f} %, {speed:.2f}x real time)"



def _remove_own_outputs(*paths: Path) -> None:
    """Remove what a refused run created (its bag and logs)."""
    import shutil

    for path in paths:
        shutil.rmtree(path, ignore_errors=True)


def _first_failure(procs: ProcessGroup) -> tuple[str, int] | None:
    """(name, exit code) of the first process that already exited with an error, or None."""
    for name, proc, _ in procs.procs:
        code = proc.poll()
        if code not in (None, 0):
            return name, code
    return None


def _running(procs: ProcessGroup, name: str) -> bool:
    return any(n == name and proc.poll() is None for n, proc, _ in procs.procs)


def _last_line(path: Path, limit: int = 200) -> str:
    """The last non-empty line of a log (cut to ``limit`` characters), or ""."""
    try:
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1][:limit] if lines else ""


def describe_exit(code: int) -> dict[str, Any]:
    """An exit code as metrics.json keeps it: the code, and the signal when a signal ended it."""
    import signal as _signal

    info: dict[str, Any] = {"exit_code": code, "signal": None}
    if code < 0:
        try:
            info["signal"] = _signal.Signals(-code).name
        except ValueError:
            info["signal"] = f"signal {-code}"
    return info


def recover_if_needed(bag_dir: Path) -> str | None:
    """Recover the bag of a recorder that did not close it (car_bag.recover); returns a note
    of what was done, or None when the bag was complete."""
    from car_bag.recover import is_complete, recover_bag

    files = sorted(bag_dir.glob("*.mcap")) if bag_dir.is_dir() else []
    if not files:
        return "the recorder left no .mcap file"
    if all(is_complete(f) for f in files) and (bag_dir / "metadata.yaml").is_file():
        return None
    try:
        results = recover_bag(bag_dir)
    except Exception as exc:  # noqa: BLE001 - whatever the damage, the run's outputs must still be written
        return f"the bag could not be recovered: {' '.join(str(exc).split())}"
    return "the bag was recovered: " + "; ".join(r.note().split(". ")[0] for r in results)


def _wait_for_controller_reference(executor, last: dict, procs: ProcessGroup, deadline: float,
                                   timeout: float) -> dict[str, Any] | None:
    """Realtime: spin until the controller's /diagnostics says its reference is ``ok``; returns the
    run's failure (a node died, or the timeout passed) instead, or None."""
    while last["controller_reference"] != "ok":
        executor.spin_once(timeout_sec=0.1)
        died = _first_failure(procs)
        if died is not None:
            return {"node": died[0], **describe_exit(died[1])}
        if time.monotonic() > deadline:
            return {"node": None, "timeout_s": timeout}
    return None


def _start_live(procs: ProcessGroup, args: argparse.Namespace, quiet: bool) -> None:
    """``--live``: the Foxglove bridge (car_bag.live_node), stopped with the run like any node."""
    host, port = args.live_host, args.live_port
    procs.start("live", [sys.executable, "-m", "car_bag.live_node", "--ros-args", *_p("host", host), *_p("port", port)])
    if not quiet:
        print(f"[car run] live view on ws://{host}:{port} (Foxglove: Open connection > Foxglove WebSocket)",
              file=sys.stderr, flush=True)


def run_ros(scenario: Scenario, out_dir: Path, args: argparse.Namespace | None = None) -> dict[str, Any]:
    """Run ``scenario`` over ROS into ``out_dir``; returns the metrics.

    Refused (ValueError, before any process starts): another simulator on the domain. A node that
    dies, or a run past its timeout, ends the run: the others are stopped (the recorder last, so its
    bag closes; a bag a killed recorder left is recovered), and the outputs hold what the bag has,
    with ``run.complete: false`` and which node died, how, and its log in metrics.json."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.signals import SignalHandlerOptions

    mode = getattr(args, "mode", None) or "lockstep"
    domain = getattr(args, "domain_id", None)
    timeout = getattr(args, "timeout", None) or max(120.0, 60.0 * scenario.duration)
    quiet = getattr(args, "quiet", False)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bag_dir = out_dir / "bag"
    if bag_dir.exists():
        import shutil
        shutil.rmtree(bag_dir)
    env = ros_environment(domain)
    log_dir = out_dir / "logs"
    placement = plan_placement(getattr(args, "placement", None) or "auto", mode)
    if "recorder" in placement:  # the visualizer only listens, as the recorder does: off the loop's CPU
        placement["visualizer"] = placement["recorder"]
    # A light observer: first to see that no other simulator is on the domain, then for progress
    # output, the simulator's 1 Hz /diagnostics (not /clock, whose 1 kHz wake-ups would take CPU
    # from the loop).
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE") if k in env})
    context = rclpy.Context()
    # Keep Python's own SIGINT handling: Ctrl-C raises KeyboardInterrupt here, and leaving the
    # ProcessGroup stops every process (rclpy's handler would only shut the context down).
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("car_run_observer", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        check_started = time.monotonic()
        check_s = getattr(args, "domain_check", None)
        check_s = DISCOVERY_S if check_s is None else float(check_s)
        intruder = other_simulator(node, min(GRAPH_CHECK_S, check_s)) if check_s > 0 else None
        if intruder:
            raise refusal(env, intruder)
        if not quiet:
            print(f"[car run] {mode}; {describe_placement(placement)}", file=sys.stderr, flush=True)
        last: dict[str, Any] = {"clock": None, "controller_reference": None}

        def on_diagnostics(msg: DiagnosticArray) -> None:
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                if status.name == "simulator" and "sim_time" in values:
                    last["clock"] = int(round(float(values["sim_time"]) * 1e9))
                elif status.name == "controller":
                    last["controller_reference"] = values.get("reference")

        node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
        started = time.monotonic()
        failure: dict[str, Any] | None = None
        with ProcessGroup(env, log_dir=log_dir, placement=placement) as procs:
            procs.start_node("recorder", _p("use_sim_time", True) + _p("output", str(bag_dir))
                             + ["-p", "topics:=" + json.dumps(RECORDED_TOPICS)])
            procs.start_node("visualizer", visualizer_args(scenario))
            procs.start_node("planner", planner_args(scenario))
            procs.start_node("controller", controller_args(scenario, mode))
            if getattr(args, "live", False):
                _start_live(procs, args, quiet)
            # Still listening (our three nodes publish neither odom nor /clock) before our simulator.
            intruder = None if check_s <= 0 else other_simulator(
                node, max(0.0, check_s - (time.monotonic() - check_started)), names=("simulator",),
                topics=("odom", "/clock"))
            if intruder:
                procs.stop_all()
                _remove_own_outputs(bag_dir, log_dir)
                raise refusal(env, intruder)
            if mode == "realtime":
                # Realtime does not wait for anyone: start the clock only once the controller holds
                # its reference, so the run is the scenario's and not a standstill before it.
                failure = _wait_for_controller_reference(executor, last, procs, started + timeout, timeout)
            # The state topics' subscribers the simulator waits for before t = 0: the controller, the
            # recorder (which subscribes only once the simulator's publishers exist) and the visualizer
            # (it subscribes drive_cmd too, only to be counted beside the recorder there), so neither the
            # bag nor the drawing misses the first states. The steps themselves wait for the controller only.
            sim_args = simulator_args(scenario, WAIT_FOR_SUBSCRIBERS, mode)
            if getattr(args, "live", False):
                sim_args += ["-p", "wait_for_nodes:=[live]"]  # the bridge has found the simulator at t = 0
            sim = procs.start_node("simulator", sim_args) if failure is None else None
            next_print = next_graph_check = time.monotonic() + 1.0
            while sim is not None and sim.poll() is None:
                executor.spin_once(timeout_sec=0.2)
                died = _first_failure(procs)
                if died is not None:
                    failure = {"node": died[0], **describe_exit(died[1])}
                    break
                now = time.monotonic()
                if now >= next_graph_check:
                    joined = second_simulator(node)
                    if joined:
                        failure = {"node": None, "joined": joined}
                        break
                    next_graph_check = now + 1.0
                if now - started > timeout:
                    failure = {"node": None, "timeout_s": timeout}
                    break
                if now >= next_print and not quiet:
                    print(f"[car run] {_progress(last['clock'], scenario.duration, started)}", file=sys.stderr,
                          flush=True)
                    next_print = now + 1.0
            if failure is None and sim is not None and sim.returncode != 0:
                failure = {"node": "simulator", **describe_exit(sim.returncode)}
            wall = time.monotonic() - started
            recorder_running = _running(procs, "recorder")
            for name in ("simulator", "controller", "planner", "visualizer", "recorder"):
                if name not in procs:   # the simulator, when the run failed before its start
                    continue
                code = procs.stop(name, timeout=10.0)
                if name == "recorder" and code not in (0, None, -2) and failure is None:
                    failure = {"node": "recorder", **describe_exit(code), "at_stop": recorder_running}
            if "live" in procs:
                procs.stop("live", timeout=5.0)  # the viewer's server goes with the run
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    placement_problems = procs.placement_problems()
    for problem in placement_problems:
        print(f"[car run] warning: placement not applied to {problem}", file=sys.stderr, flush=True)
    extra = {"mode": mode, "transport": "ros", "placement": describe_placement(placement),
             "placement_problems": placement_problems, "wall_time_s": round(wall, 3),
             # sim s per wall s of a run that reached its end (an incomplete one ran less than its duration)
             "real_time_factor": round(scenario.duration / wall, 3) if wall and failure is None else None,
             "complete": failure is None}
    if failure is not None:
        if failure["node"] is not None:
            failure["log"] = str(log_dir / f"{failure['node']}.log")
            failure["last_log_line"] = _last_line(log_dir / f"{failure['node']}.log")
        extra["died"] = failure
        extra["incomplete"] = _failure_text(failure)
    return _write_outputs(out_dir, bag_dir, scenario, extra, figures=not getattr(args, "no_figures", False))


def _failure_text(failure: Mapping[str, Any]) -> str:
    """One line: which node died and how, and where its log is."""
    if failure.get("joined"):
        return (f"another simulator joined the domain during the run ({failure['joined']}), so the bag would mix "
                "two cars: stop it, or run on a free domain with --domain-id N")
    if failure["node"] is None:
        return f"the run did not finish within {failure['timeout_s']:g} s of wall time (--timeout)"
    how = f"killed by {failure['signal']}" if failure.get("signal") else f"exit code {failure['exit_code']}"
    # A node that exits with an error code says why in its last line; a signal leaves no reason.
    said = f": {failure['last_log_line']}" if failure.get("last_log_line") and not failure.get("signal") else ""
    if failure.get("at_stop"):
        return f"the {failure['node']} did not stop cleanly when asked at the end ({how}); see {failure['log']}"
    return f"the {failure['node']} died ({how}{said}); see {failure['log']}"


def _write_outputs(out_dir: Path, bag_dir: Path, scenario: Scenario, extra: dict[str, Any],
                   figures: bool) -> dict[str, Any]:
    """The run's outputs from its bag (recovered first if the recorder did not close it); an
    incomplete run writes what the bag holds, and at least metrics.json saying why."""
    from car_bag.export import trajectory_from_bag
    from car_tools.metrics import json_safe
    from car_tools.report import METRICS_JSON, SCENARIO_YAML, write_run_outputs, write_scenario_yaml

    complete = extra["complete"]
    recovery = recover_if_needed(bag_dir)
    if recovery:
        extra["bag"] = recovery
        print(f"[car run] {recovery}", file=sys.stderr, flush=True)
    gaps: dict[str, int] = {}
    try:
        arrays = trajectory_from_bag(bag_dir, gaps=gaps)
    except Exception as exc:  # noqa: BLE001 - a broken bag must not lose the rest of the outputs
        if complete:
            raise
        arrays, extra["bag_error"] = None, " ".join(str(exc).split())
    if arrays is not None:
        expected = scenario.steps + 1
        extra.update({"states": int(len(arrays["t"])), "expected_states": expected,
                      "states_without_joint_states": gaps["without_joint_states"],
                      "states_without_command": gaps["without_command"]})
        # Realtime: the controller answers the newest state it has, so states without a command of
        # their own are expected there (each holds the command before it, as the simulator does).
        missed_commands = gaps["without_command"] if extra.get("mode") != "realtime" else 0
        if complete and (len(arrays["t"]) != expected or gaps["without_joint_states"] or missed_commands):
            print(f"[car run] warning: the bag holds {len(arrays['t'])} states (expected {expected}); "
                  f"{gaps['without_joint_states']} without joint_states, {gaps['without_command']} without a "
                  f"command: the recorder missed messages", file=sys.stderr)
        if len(arrays["t"]) >= 2 or complete:
            try:
                return write_run_outputs(out_dir, arrays, scenario, figures=figures, extra=extra)
            except Exception as exc:  # noqa: BLE001 - too little data for the metrics: keep the rest
                if complete:
                    raise
                extra["metrics_error"] = " ".join(str(exc).split())
    write_scenario_yaml(out_dir / SCENARIO_YAML, scenario)
    metrics = {"run": json_safe(extra), "files": sorted([METRICS_JSON, SCENARIO_YAML])}
    (out_dir / METRICS_JSON).write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return metrics
