"""``car bench``: how fast the ROS loop runs, measured against a bare rclpy ping-pong in the same run.

Prints (all measured now, on this machine):
1. the bare rclpy ping-pong rate between two processes (round trips/s);
2. the lockstep loop of the simulator against a trivial echo controller (steps/s) and its ratio
   to the ping-pong (issue goal: >= 0.6);
3. the full lockstep loop (simulator, planner, controller) on a chapter scenario at 1 kHz
   control: steps/s, real-time factor, and its ratio to the ping-pong, placed as ``car run``
   places it (:mod:`car_tools.placement`: the loop on one CPU, ``SCHED_BATCH``) and, for
   comparison, with default scheduling; then the same scenario as a whole ``car run`` with the
   recorder on;
4. realtime mode at 1 kHz (the default control period) and at 100 Hz, simulator, planner and
   controller on the default scenario: the simulator's tick rate and period jitter p99 (its own
   log), the state rate and odom-to-command latency p99 seen by a separate observer process
   (this one), and the CPU the simulator and the controller use (process CPU time over wall
   time in the measured window, from /proc: 100 % is one core).
"""
from __future__ import annotations

import argparse
import os
import re
import struct
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from car_common.contract import DIAGNOSTICS, DRIVE_CMD, ODOM


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="fig05_approxlin_sinusoid",
                        help="chapter scenario for the full loop (default %(default)s)")
    parser.add_argument("--duration", type=float, default=5.0, help="sim seconds of the full loop run")
    parser.add_argument("--echo-steps", type=int, default=5000, help="steps of the echo-controller loop")
    parser.add_argument("--realtime-seconds", type=float, default=10.0, help="wall seconds of the realtime run")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: env or 57)")
    parser.add_argument("--repeat", type=int, default=3,
                        help="alternations of ping-pong and loops; medians are reported (default %(default)s)")
    parser.add_argument("--skip", action="append", default=[], choices=("echo", "full", "realtime"),
                        help="skip a part")


def _sim_rate_from_log(log: Path) -> tuple[int, float]:
    text = log.read_text(errors="replace")
    m = re.search(r"after (\d+) steps in ([0-9.]+) s wall", text)
    if not m:
        raise RuntimeError(f"no loop summary in {log}")
    return int(m.group(1)), float(m.group(2))


def full_loop(scenario_name: str, duration: float, domain: int, record: bool, placement: str = "auto") -> dict:
    """The lockstep loop of a chapter scenario: simulator, planner and controller processes.

    With ``record`` it is a whole ``car run`` (recorder on, outputs written from the bag);
    the rate is the simulator's own count of steps over its loop's wall time either way.
    ``placement`` is ``car run --placement``.
    """
    from car_tools.placement import plan
    from car_tools.processes import ProcessGroup, ros_environment
    from car_tools.ros_run import controller_args, planner_args, run_ros, simulator_args
    from car_tools.scenario import load_scenario

    scenario = load_scenario(scenario_name, [f"duration={duration}", "control_period=0.001"])
    out = Path(tempfile.mkdtemp(prefix="car_bench_"))
    if record:
        args = argparse.Namespace(mode="lockstep", domain_id=domain, no_figures=True, quiet=True, timeout=None,
                                  placement=placement)
        problems = run_ros(scenario, out, args)["run"]["placement_problems"]
    else:
        with ProcessGroup(ros_environment(domain), log_dir=out / "logs",
                          placement=plan(placement, "lockstep")) as procs:
            procs.start_node("planner", planner_args(scenario))
            procs.start_node("controller", controller_args(scenario, "lockstep"))
            sim = procs.start_node("simulator", simulator_args(scenario, 1, "lockstep"))
            sim.wait(60 + 60 * duration)
        problems = procs.placement_problems()
    if problems:  # never report unplaced numbers as placed
        raise RuntimeError("placement not applied to " + "; ".join(problems))
    steps, wall = _sim_rate_from_log(out / "logs" / "simulator.log")
    return {"steps": steps, "wall_s": wall, "steps_per_s": steps / wall, "real_time_factor": steps * 0.001 / wall,
            "out": str(out)}


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far (s), from /proc/<pid>/stat."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait_for_reference(node, timeout: float) -> None:
    """Spin ``node`` until the controller's /diagnostics says its reference is ok (as ``car run``)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    seen = {"ok": False}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == "controller" and any(kv.key == "reference" and kv.value == "ok" for kv in st.values):
                seen["ok"] = True

    sub = node.create_subscription(DiagnosticArray, DIAGNOSTICS, on_diag, 10)
    deadline = time.monotonic() + timeout
    while not seen["ok"] and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_subscription(sub)
    if not seen["ok"]:
        raise RuntimeError("realtime loop: the controller never reported its reference")


def realtime_loop(seconds: float, processes, period: float = 0.001) -> dict:
    """Simulator, planner and controller in realtime at ``period`` (default scenario); this
    process observes odom and drive_cmd."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from car_common.ros.loops import SubscriptionPoller
    from car_tools.ros_run import controller_args, planner_args, simulator_args
    from car_tools.scenario import load_scenario

    # The reference is long enough for the whole run: the car tracks it all the time.
    scenario = load_scenario("default", [f"control_period={period}", f"duration={seconds + 20}"])
    processes.start_node("planner", planner_args(scenario))
    controller = processes.start_node("controller", controller_args(scenario, "realtime"))
    node = rclpy.create_node("bench_observer")
    _wait_for_reference(node, 60.0)
    sim = processes.start_node("simulator", simulator_args(scenario, 0, "realtime"))
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    odom_arrival: dict[int, float] = {}
    odom_times: list[float] = []
    latencies: list[float] = []

    # The observer must not add latency of its own: raw subscriptions (only the header stamp,
    # the first field of both messages, is read) and a poller on just these two topics.
    def stamp_of(data: bytes) -> int:
        sec, nanosec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
        return sec * 1_000_000_000 + nanosec

    def on_odom(data: bytes) -> None:
        now = time.perf_counter()
        odom_times.append(now)
        odom_arrival[stamp_of(data)] = now

    def on_cmd(data: bytes) -> None:
        now = time.perf_counter()
        t = odom_arrival.pop(stamp_of(data), None)
        if t is not None:
            latencies.append(now - t)

    subs = [node.create_subscription(Odometry, ODOM, on_odom, qos, raw=True),
            node.create_subscription(JointState, DRIVE_CMD, on_cmd, qos, raw=True)]
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    poller = SubscriptionPoller(node, subs, executor, service_period=0.5)
    # warm-up: wait for the loop to run, then measure for `seconds`
    deadline = time.monotonic() + 30
    while len(latencies) < 50 and time.monotonic() < deadline:
        poller.poll(0.05)
    odom_times.clear()
    latencies.clear()
    cpu0 = {name: _cpu_seconds(p.pid) for name, p in (("simulator", sim), ("controller", controller))}
    wall0 = time.monotonic()
    end = wall0 + seconds
    while time.monotonic() < end:
        poller.poll(0.02)
    wall = time.monotonic() - wall0
    poller.close()
    cpu = {name: 100.0 * (_cpu_seconds(p.pid) - cpu0[name]) / wall
           for name, p in (("simulator", sim), ("controller", controller))}
    states_seen = len(odom_times)
    executor.remove_node(node)
    node.destroy_node()
    if len(odom_times) < 10:
        raise RuntimeError("realtime loop: too few states observed")
    processes.stop("simulator")  # SIGINT: it logs its realtime statistics so far
    m = re.search(r"realtime: (\d+) ticks, rate ([0-9.]+) Hz, period jitter p99 ([0-9.]+) ms.*?overruns (\d+)",
                  (processes.log_dir / "simulator.log").read_text(errors="replace"))
    periods = np.diff(np.array(odom_times))
    jitter = np.abs(periods - period)
    return {"rate_hz": (len(odom_times) - 1) / (odom_times[-1] - odom_times[0]),
            "jitter_p99_ms": float(np.percentile(jitter, 99) * 1e3),
            "latency_p99_ms": float(np.percentile(latencies, 99) * 1e3) if latencies else float("nan"),
            "latency_median_ms": float(np.median(latencies) * 1e3) if latencies else float("nan"),
            "commands_observed": len(latencies), "states_observed": states_seen,
            "sim_rate_hz": float(m.group(2)) if m else float("nan"),
            "sim_jitter_p99_ms": float(m.group(3)) if m else float("nan"),
            "sim_overruns": int(m.group(4)) if m else -1,
            "cpu_simulator_pct": cpu["simulator"], "cpu_controller_pct": cpu["controller"]}


def print_realtime(period: float, seconds: float, env) -> dict:
    """Measure the realtime loop at ``period`` and print its numbers."""
    from car_tools.processes import ProcessGroup

    with ProcessGroup(env, log_dir=Path(tempfile.mkdtemp(prefix="car_bench_rt_"))) as procs:
        rt = realtime_loop(seconds, procs, period)
    hz = 1.0 / period
    label = f"realtime {hz:.0f} Hz"
    print(f"  {label}, simulator ticks: {rt['sim_rate_hz']:.2f} Hz ({100 * (rt['sim_rate_hz'] / hz - 1):+.2f} %), "
          f"period jitter p99 {rt['sim_jitter_p99_ms']:.3f} ms, {rt['sim_overruns']} overruns "
          f"(goal: rate within 1 %, p99 < 2 ms)", flush=True)
    print(f"  {label}, seen by a subscriber: {rt['rate_hz']:.2f} Hz, arrival jitter p99 {rt['jitter_p99_ms']:.3f} ms, "
          f"odom->command latency p99 {rt['latency_p99_ms']:.3f} ms (median {rt['latency_median_ms']:.3f} ms, "
          f"{rt['commands_observed']} of {rt['states_observed']} states answered by a command of their own)",
          flush=True)
    print(f"  {label}, CPU (process time / wall time, 100 % = one core): simulator {rt['cpu_simulator_pct']:.1f} %, "
          f"controller {rt['cpu_controller_pct']:.1f} %", flush=True)
    return rt


def run(args: argparse.Namespace) -> int:
    import rclpy

    from car_tools.loop_bench import lockstep_rate, ping_pong_rate
    from car_tools.processes import ProcessGroup, ros_environment

    domain = args.domain_id if args.domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID", "57"))
    env = ros_environment(domain)
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "AMENT_PREFIX_PATH")
                       if k in env})
    print(f"car bench: ROS_DOMAIN_ID={domain}, {os.cpu_count()} cores", flush=True)
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # Ctrl-C: KeyboardInterrupt, clean stop
    try:
        # The machine's speed drifts between seconds; so the ping-pong and the loops are measured
        # in alternation, `--repeat` times, and each ratio is that of the medians.
        from car_tools.placement import describe, plan

        print(f"  car run's lockstep placement: {describe(plan('auto', 'lockstep'))}", flush=True)
        rates: dict[str, list[float]] = {"ping-pong": [], "echo": [], "full": [], "full unplaced": [],
                                         "car run": []}
        for rep in range(args.repeat):
            with ProcessGroup(env) as procs:
                rates["ping-pong"].append(ping_pong_rate(procs))
            line = f"  [{rep + 1}/{args.repeat}] ping-pong {rates['ping-pong'][-1]:6.0f}/s"
            if "echo" not in args.skip:
                with ProcessGroup(env) as procs:
                    rates["echo"].append(lockstep_rate(procs, steps=args.echo_steps))
                line += f", echo loop {rates['echo'][-1]:6.0f} steps/s"
            if "full" not in args.skip:
                # placed and unplaced in alternating order, so neither always runs first
                for key, placement in (("full", "auto"), ("full unplaced", "none"))[::1 if rep % 2 == 0 else -1]:
                    rates[key].append(full_loop(args.scenario, args.duration, domain, record=False,
                                                placement=placement)["steps_per_s"])
                line += (f", full loop {rates['full'][-1]:6.0f} steps/s"
                         f" (default scheduling {rates['full unplaced'][-1]:6.0f})")
            print(line, flush=True)
        if "full" not in args.skip:
            rates["car run"].append(full_loop(args.scenario, args.duration, domain, record=True)["steps_per_s"])
        med = {k: float(np.median(v)) for k, v in rates.items() if v}
        pp = med["ping-pong"]
        print(f"  rclpy ping-pong, 2 processes (median):  {pp:8.0f} round trips/s", flush=True)
        if "echo" in med:
            print(f"  lockstep, simulator + echo controller:  {med['echo']:8.0f} steps/s   "
                  f"ratio {med['echo'] / pp:.2f} (goal >= 0.6)", flush=True)
        if "full" in med:
            print(f"  lockstep full loop ({args.scenario}, 1 kHz; simulator, planner, controller): "
                  f"{med['full']:8.0f} steps/s, real-time factor {med['full'] * 0.001:.2f}, "
                  f"ratio {med['full'] / pp:.2f} (goal >= 0.6)", flush=True)
            print(f"  the same with default scheduling (--placement none): {med['full unplaced']:8.0f} steps/s, "
                  f"ratio {med['full unplaced'] / pp:.2f}", flush=True)
            print(f"  the same as a whole `car run` (recorder on): {med['car run']:8.0f} steps/s, "
                  f"real-time factor {med['car run'] * 0.001:.2f}, ratio {med['car run'] / pp:.2f}", flush=True)
        if "realtime" not in args.skip:
            for period in (0.001, 0.01):
                print_realtime(period, args.realtime_seconds, env)
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    add_arguments(p)
    sys.exit(run(p.parse_args()))
