"""``car run`` over ROS: every node a separate process, sim time, lockstep by default.

Order: recorder, planner, controller, then the simulator, which waits (``wait_for_subscribers``)
until the controller and the recorder listen to its state topics and the controller publishes
``drive_cmd``; the controller holds its first answer until the latched reference has arrived.
The run ends when the simulator exits at the scenario's duration; then the controller and planner
are stopped and the recorder is stopped last (SIGINT), which closes the bag. The outputs of
design.md, "Runs", are then written from the bag, so a ROS run's files describe what went over
the wire. Ctrl-C stops every process (no orphans).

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
from typing import Any

from car_tools.placement import describe as describe_placement
from car_tools.placement import plan as plan_placement
from car_tools.processes import ProcessGroup, ros_environment
from car_tools.scenario import Scenario

RECORDED_TOPICS = ["odom", "joint_states", "drive_cmd", "/clock", "/diagnostics", "reference_spec",
                   "reference_trajectory", "reference_path", "goal_pose", "cmd_vel", "initialpose"]


def _p(name: str, value: Any) -> list[str]:
    """``-p name:=value`` with the value written as ROS parameter YAML."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float):
        text = repr(value)
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(repr(float(v)) for v in value) + "]"
    elif isinstance(value, str):
        text = value
    else:
        text = str(value)
    return ["-p", f"{name}:={text}"]


def simulator_args(s: Scenario, subscribers: int, mode: str) -> list[str]:
    v = s.vehicle
    a, n = v.actuators, v.noise
    args = _p("wheelbase", v.wheelbase) + _p("model", v.model) + _p("initial_state", list(s.initial_state))
    args += _p("mode", mode) + _p("control_period", s.control_period) + _p("substeps", v.substeps)
    args += _p("duration", s.duration) + _p("wheel_radius", v.wheel_radius)
    args += _p("wait_for_subscribers", subscribers)
    # The vehicle config is fully resolved here: pass every option explicitly (0 / -1 = off).
    inf = float("inf")
    args += _p("steering_angle_limit", 0.0 if a.steering_angle_limit == inf else a.steering_angle_limit)
    args += _p("steering_rate_limit", 0.0 if a.steering_rate_limit == inf else a.steering_rate_limit)
    args += _p("speed_limit", 0.0 if a.speed_limit == inf else a.speed_limit)
    args += _p("steering_time_constant", float(a.steering_time_constant)) + _p("command_delay", float(a.command_delay))
    args += _p("position_noise_std", float(n.position_std)) + _p("heading_noise_std", float(n.heading_std))
    args += _p("steering_noise_std", float(n.steering_std)) + _p("noise_seed", int(n.seed))
    return args


def planner_args(s: Scenario) -> list[str]:
    """The planner's parameters for ``s``: the same reference the headless runner builds."""
    from car_control.planner_node import planner_arguments

    r = s.reference
    return planner_arguments(reference_kind=r.kind, curve=r.curve, curve_params=dict(r.params),
                             start_time=float(r.start_time), duration=s.duration, sample_period=s.control_period,
                             direction=r.direction, goal=list(r.goal), wheelbase=s.vehicle.wheelbase)


def controller_args(s: Scenario, mode: str, reference_timeout: float = 20.0) -> list[str]:
    """The controller's parameters for ``s``. ``reference_timeout`` (wall s) is how long the first
    state may wait for the latched reference: generous, so a loaded machine cannot change the run."""
    from car_control.controller_node import controller_arguments

    return controller_arguments(s.strategy.name, dict(s.strategy.gains), wheelbase=s.vehicle.wheelbase, mode=mode,
                                control_period=s.control_period, reference_timeout=reference_timeout)


def _progress(clock_ns: int | None, total: float, started: float) -> str:
    if clock_ns is None:
        return "waiting for the simulator..."
    t = clock_ns * 1e-9
    wall = time.monotonic() - started
    return f"sim time {t:7.2f} / {total:.2f} s  ({100 * t / total:5.1f} %, {t / wall if wall > 0 else 0:.2f}x real time)"


def run_ros(scenario: Scenario, out_dir: Path, args: argparse.Namespace | None = None) -> dict[str, Any]:
    """Run ``scenario`` over ROS into ``out_dir``; returns the metrics."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.signals import SignalHandlerOptions

    from car_sim.bag.export import trajectory_from_bag
    from car_tools.report import write_run_outputs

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
    if not quiet:
        print(f"[car run] {mode}; {describe_placement(placement)}", file=sys.stderr, flush=True)
    started = time.monotonic()
    context = None
    with ProcessGroup(env, log_dir=log_dir, placement=placement) as procs:
        procs.start_node("recorder", _p("use_sim_time", True) + _p("output", str(bag_dir))
                         + ["-p", "topics:=" + json.dumps(RECORDED_TOPICS)])
        procs.start_node("planner", planner_args(scenario))
        procs.start_node("controller", controller_args(scenario, mode))
        sim = procs.start_node("simulator", simulator_args(scenario, 2, mode))
        # A light observer for progress output: the simulator's 1 Hz /diagnostics (not /clock,
        # whose 1 kHz wake-ups would take CPU from the loop).
        os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE") if k in env})
        context = rclpy.Context()
        # Keep Python's own SIGINT handling: Ctrl-C raises KeyboardInterrupt here, and leaving the
        # ProcessGroup stops every process (rclpy's handler would only shut the context down).
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("car_run_observer", context=context)
        last = {"clock": None}

        def on_diagnostics(msg: DiagnosticArray) -> None:
            for status in msg.status:
                if status.name == "simulator":
                    values = {kv.key: kv.value for kv in status.values}
                    if "sim_time" in values:
                        last["clock"] = int(round(float(values["sim_time"]) * 1e9))

        node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        next_print = time.monotonic() + 1.0
        try:
            while sim.poll() is None:
                executor.spin_once(timeout_sec=0.2)
                procs.check_alive()
                now = time.monotonic()
                if now - started > timeout:
                    raise RuntimeError(f"the run did not finish within {timeout:.0f} s of wall time")
                if now >= next_print and not quiet:
                    print(f"[car run] {_progress(last['clock'], scenario.duration, started)}", file=sys.stderr,
                          flush=True)
                    next_print = now + 1.0
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=context)
        if sim.returncode != 0:
            raise RuntimeError(f"simulator exited with code {sim.returncode}; see {log_dir / 'simulator.log'}")
        wall = time.monotonic() - started
        for name in ("controller", "planner", "recorder"):
            code = procs.stop(name, timeout=10.0)
            if name == "recorder" and code not in (0, None, -2):
                raise RuntimeError(f"recorder exited with code {code}; see {log_dir / 'recorder.log'}")
    placement_problems = procs.placement_problems()
    for problem in placement_problems:
        print(f"[car run] warning: placement not applied to {problem}", file=sys.stderr, flush=True)
    gaps: dict[str, int] = {}
    arrays = trajectory_from_bag(bag_dir, gaps=gaps)
    expected = scenario.steps + 1
    extra = {"mode": mode, "transport": "ros", "placement": describe_placement(placement),
             "placement_problems": placement_problems,
             "wall_time_s": round(wall, 3), "states": int(len(arrays["t"])),
             "expected_states": expected, "real_time_factor": round(scenario.duration / wall, 3) if wall else None,
             "states_without_joint_states": gaps["without_joint_states"],
             "states_without_command": gaps["without_command"]}
    if len(arrays["t"]) != expected or gaps["without_joint_states"] or gaps["without_command"]:
        print(f"[car run] warning: the bag holds {len(arrays['t'])} states (expected {expected}); "
              f"{gaps['without_joint_states']} without joint_states, {gaps['without_command']} without a "
              f"command: the recorder missed messages", file=sys.stderr)
    return write_run_outputs(out_dir, arrays, scenario, figures=not getattr(args, "no_figures", False), extra=extra)
