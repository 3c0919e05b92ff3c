"""Soak: a long lockstep ``car run`` with every node and the recorder, watched from outside.

Runs ``car run SCENARIO --set duration=D`` (default: ``default``, 600 s of sim time at the
scenario's 1 kHz) and samples the resident memory (``VmRSS`` of ``/proc/<pid>/status``) of every
process of the run (planner, controller, simulator, recorder and the ``car`` process itself)
every ``--interval`` wall seconds. Prints, per process: RSS when stepping starts, after warm-up,
at the end of stepping, the peak (``VmHWM``), and the growth after warm-up; then the run's own
counts (states recorded vs expected, states without joint_states / command: messages lost),
the wall time, and the start-up time to the first step.

Start-up time to the first step = from launching ``car run`` to the later of the simulator's
first published state (its log: "finished ... in W s wall" counts from it) and the controller
taking in its reference (its log: "received reference_..."; in lockstep it holds the first state
until then), both read from the nodes' log time stamps (wall clock). It covers process start,
DDS discovery and the reference hand-over; it must not depend on ``duration``.

    python benchmarks/soak.py [--duration 600] [--scenario default] [--interval 1] [--warmup 30]
                              [--out DIR] [--json FILE]

A benchmark: it prints numbers and asserts nothing. Numbers measured on a shared, loaded
machine are pessimistic.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NODES = ("planner", "controller", "simulator", "recorder")


def children(pid: int) -> list[int]:
    """Direct children of ``pid`` (every thread's children list)."""
    out: list[int] = []
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            try:
                text = Path(f"/proc/{pid}/task/{task}/children").read_text()
            except OSError:
                continue
            out += [int(c) for c in text.split()]
    except OSError:
        pass
    return out


def descendants(pid: int) -> list[int]:
    seen, todo = [], [pid]
    while todo:
        p = todo.pop()
        for c in children(p):
            if c not in seen:
                seen.append(c)
                todo.append(c)
    return seen


def label(pid: int) -> str | None:
    """The node a process runs, from its command line (None for helpers)."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return None
    text = " ".join(a.decode(errors="replace") for a in argv)
    for node in NODES:
        if re.search(rf"(^|[/ ._]){node}(_node)?(\.py)?( |$)", text):
            return node
    return None


def status_kb(pid: int, field: str) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


_LOG = r"\[\w+\] \[([0-9.]+)\] \[{node}\]: "


def sim_stepping(log_dir: Path) -> tuple[float | None, float | None]:
    """(wall time stamp of the simulator's first published state, wall s it spent stepping), from
    its 'finished ... in W s wall' log line."""
    try:
        text = (log_dir / "simulator.log").read_text(errors="replace")
    except OSError:
        return None, None
    m = re.search(_LOG.format(node="simulator") + r"finished at t=\S+ s after \d+ steps in ([0-9.]+) s wall", text)
    if not m:
        return None, None
    return float(m.group(1)) - float(m.group(2)), float(m.group(2))


def reference_taken(log_dir: Path) -> float | None:
    """Wall time stamp of the controller's first 'received reference_...' log line."""
    try:
        text = (log_dir / "controller.log").read_text(errors="replace")
    except OSError:
        return None
    m = re.search(_LOG.format(node="controller") + r"received (reference_\w+|goal_pose)", text)
    return float(m.group(1)) if m else None


def growth(series: list[tuple[float, int]], start: float, end: float) -> tuple[int | None, int | None]:
    """(RSS at ``start``, RSS at ``end``), kB: the first sample at or after ``start`` and the last
    at or before ``end``."""
    after = [kb for t, kb in series if t >= start]
    before = [kb for t, kb in series if t <= end]
    return (after[0] if after else None), (before[-1] if before else None)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--duration", type=float, default=600.0, help="sim seconds (default 600)")
    ap.add_argument("--interval", type=float, default=1.0, help="RSS sampling period, wall s")
    ap.add_argument("--warmup", type=float, default=30.0, help="wall s after the first step left out of the growth")
    ap.add_argument("--out", default=None, help="run folder (default: a temporary one)")
    ap.add_argument("--json", default=None, help="also write the numbers here")
    ap.add_argument("--domain-check", type=float, default=None,
                    help="passed to car run (default: its own, 3 s of listening for another simulator)")
    args = ap.parse_args(argv)

    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="soak_")) / "run"
    cmd = [sys.executable, "-m", "car_tools.cli", "run", args.scenario, "--set", f"duration={args.duration:g}",
           "--out", str(out), "--no-figures"]
    if args.domain_check is not None:
        cmd += ["--domain-check", f"{args.domain_check:g}"]
    print(f"[soak] {' '.join(cmd)}", flush=True)
    series: dict[str, list[tuple[float, int]]] = {}
    peaks: dict[str, int] = {}
    pids: dict[int, str] = {}
    t0 = time.monotonic()
    launched = time.time()
    proc = subprocess.Popen(cmd, cwd=ROOT)
    series["car"] = []
    try:
        while proc.poll() is None:
            now = time.monotonic() - t0
            for pid in descendants(proc.pid):
                if pid not in pids:
                    name = label(pid)
                    if name is not None:
                        pids[pid] = name
            for pid, name in [(proc.pid, "car"), *pids.items()]:
                kb = status_kb(pid, "VmRSS")
                if kb is None:
                    continue
                series.setdefault(name, []).append((now, kb))
                hwm = status_kb(pid, "VmHWM")
                if hwm is not None:
                    peaks[name] = max(peaks.get(name, 0), hwm)
            time.sleep(args.interval)
    except KeyboardInterrupt:
        proc.terminate()
        raise
    code = proc.wait()
    total = time.monotonic() - t0
    metrics = {}
    try:
        metrics = json.loads((out / "metrics.json").read_text()).get("run", {})
    except (OSError, ValueError):
        pass
    first_state, stepping = sim_stepping(out / "logs")
    taken = reference_taken(out / "logs")
    wall = metrics.get("wall_time_s")
    startup = None
    if first_state is not None and taken is not None:
        startup = max(first_state, taken) - launched
    step_start = (startup or 0.0)
    step_end = (first_state - launched + stepping) if first_state is not None and stepping else total
    warm = step_start + args.warmup
    report = {"command": " ".join(cmd), "exit_code": code, "total_wall_s": round(total, 1),
              "run_wall_s": wall, "stepping_wall_s": stepping,
              "reference_taken_s": None if taken is None else round(taken - launched, 2),
              "first_state_s": None if first_state is None else round(first_state - launched, 2),
              "startup_to_first_step_s": None if startup is None else round(startup, 2),
              "states": metrics.get("states"), "expected_states": metrics.get("expected_states"),
              "states_without_joint_states": metrics.get("states_without_joint_states"),
              "states_without_command": metrics.get("states_without_command"),
              "real_time_factor": metrics.get("real_time_factor"), "nodes": {}}
    print(f"[soak] exit {code}; total {total:.1f} s wall; run {wall} s; stepping {stepping} s; "
          f"after launch: simulator's first state {report['first_state_s']} s, controller took its "
          f"reference {report['reference_taken_s']} s; start-up to first step "
          f"{report['startup_to_first_step_s']} s", flush=True)
    print(f"{'process':12s} {'start MB':>9s} {'warm MB':>9s} {'end MB':>9s} {'peak MB':>9s} {'growth %':>9s}")
    for name in ("car", *NODES):
        s = series.get(name)
        if not s:
            continue
        first = growth(s, step_start, step_end)[0]
        w, e = growth(s, warm, step_end)
        pct = None if not (w and e) else 100.0 * (e - w) / w
        row = {"start_mb": first and round(first / 1024, 1), "warm_mb": w and round(w / 1024, 1),
               "end_mb": e and round(e / 1024, 1), "peak_mb": round(peaks.get(name, 0) / 1024, 1),
               "growth_pct": None if pct is None else round(pct, 2)}
        report["nodes"][name] = row
        print(f"{name:12s} {row['start_mb']!s:>9s} {row['warm_mb']!s:>9s} {row['end_mb']!s:>9s} "
              f"{row['peak_mb']!s:>9s} {row['growth_pct']!s:>9s}")
    lost = None
    if report["states"] is not None:
        lost = (report["expected_states"] - report["states"]) + (report["states_without_joint_states"] or 0) \
            + (report["states_without_command"] or 0)
    report["messages_lost"] = lost
    print(f"[soak] states {report['states']} / expected {report['expected_states']}; without joint_states "
          f"{report['states_without_joint_states']}; without command {report['states_without_command']}; "
          f"lost {lost}")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    return 0 if code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
