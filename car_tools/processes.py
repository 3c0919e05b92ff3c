"""Start the project's nodes as separate processes and always stop them (pure Python, no rclpy).

Used by ``car run`` and by the tests. Every process gets its own process group so a stop reaches
its children too; ``ProcessGroup`` is a context manager that stops everything on exit, errors and
Ctrl-C included (SIGINT, then SIGTERM, then SIGKILL).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO, Mapping, Sequence

from car_tools.placement import Placement, placed_command, problems_in_log

#: executable name -> module run with ``python -m``
NODE_MODULES = {
    "simulator": "car_sim.nodes.simulator_node",
    "planner": "car_control.nodes.planner_node",
    "controller": "car_control.nodes.controller_node",
    "recorder": "car_bag.recorder_node",
    "visualizer": "car_control.nodes.visualizer_node",
}


def ros_environment(domain_id: int | None = None, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment for ROS processes: loopback DDS, optional domain, ament index on the venv."""
    env = dict(os.environ if base is None else base)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    prefix = sys.prefix
    paths = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if prefix not in paths and (Path(prefix) / "share" / "ament_index").is_dir():
        env["AMENT_PREFIX_PATH"] = os.pathsep.join([prefix, *paths])
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("MPLBACKEND", "Agg")
    return env


def node_command(node: str, ros_args: Sequence[str] = ()) -> list[str]:
    """The command line that starts ``node`` with this Python, followed by ``--ros-args ...``."""
    if node not in NODE_MODULES:
        raise ValueError(f"unknown node {node!r}; known: {', '.join(NODE_MODULES)}")
    cmd = [sys.executable, "-m", NODE_MODULES[node]]
    if ros_args:
        cmd += ["--ros-args", *ros_args]
    return cmd


class ProcessGroup:
    """A set of child processes stopped together, in reverse start order.

    ``placement`` maps a process name to the CPUs and scheduling policy it runs with
    (:mod:`car_tools.placement`), set before the program starts; :meth:`placement_problems`
    says what could not be applied.
    """

    def __init__(self, env: Mapping[str, str] | None = None, log_dir: Path | None = None,
                 placement: Mapping[str, Placement] | None = None):
        self.env = dict(env) if env is not None else ros_environment()
        self.log_dir = log_dir
        self.placement = dict(placement or {})
        self.procs: list[tuple[str, subprocess.Popen, IO | None]] = []

    def start(self, name: str, cmd: Sequence[str]) -> subprocess.Popen:
        log: IO | None = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            log = open(self.log_dir / f"{name}.log", "wb")
        proc = subprocess.Popen(placed_command(cmd, self.placement.get(name)), env=self.env,
                                stdout=log or subprocess.DEVNULL,
                                stderr=subprocess.STDOUT if log else subprocess.DEVNULL,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        self.procs.append((name, proc, log))
        return proc

    def placement_problems(self) -> list[str]:
        """``"name: reason"`` for each placed process whose placement could not be applied, read
        from its log (the launcher reports there before the program starts; without a
        ``log_dir`` nothing can be read)."""
        problems = []
        for name, _, log in self.procs:
            if name not in self.placement or self.log_dir is None:
                continue
            if log is not None and not log.closed:
                log.flush()
            try:
                text = (self.log_dir / f"{name}.log").read_text(errors="replace")
            except OSError:
                continue
            problems += [f"{name}: {reason}" for reason in problems_in_log(text)]
        return problems

    def start_node(self, node: str, ros_args: Sequence[str] = (), name: str | None = None) -> subprocess.Popen:
        return self.start(name or node, node_command(node, ros_args))

    def check_alive(self) -> None:
        """Raise RuntimeError naming any process that already exited with an error."""
        for name, proc, _ in self.procs:
            code = proc.poll()
            if code not in (None, 0):
                raise RuntimeError(f"process {name} exited with code {code}" + self._log_hint(name))

    def _log_hint(self, name: str, lines: int = 15) -> str:
        if self.log_dir is None:
            return ""
        path = self.log_dir / f"{name}.log"
        try:
            tail = path.read_text(errors="replace").strip().splitlines()[-lines:]
        except OSError:
            return ""
        return f" (log {path}):\n" + "\n".join(tail)

    def log_tails(self, lines: int = 15) -> str:
        """Each process's exit code (None: still running) and the last ``lines`` of its log, for a
        failure report."""
        parts = []
        for name, proc, log in self.procs:
            if log is not None and not log.closed:
                log.flush()
            parts.append(f"--- {name} (exit code {proc.poll()})" + self._log_hint(name, lines))
        return "\n".join(parts)

    def __contains__(self, name: str) -> bool:
        """Whether a process of this name was started."""
        return any(n == name for n, _, _ in self.procs)

    def stop(self, name: str, timeout: float = 5.0) -> int | None:
        for n, proc, log in self.procs:
            if n == name:
                return _stop(proc, timeout)
        raise KeyError(name)

    def stop_all(self, timeout: float = 5.0) -> dict[str, int | None]:
        codes: dict[str, int | None] = {}
        for name, proc, log in reversed(self.procs):
            codes[name] = _stop(proc, timeout)
            if log:
                log.close()
        return codes

    def __enter__(self) -> "ProcessGroup":
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()


def _stop(proc: subprocess.Popen, timeout: float) -> int | None:
    """SIGINT the process group, then SIGTERM, then SIGKILL; returns the exit code."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(wait)
        except subprocess.TimeoutExpired:
            continue
    # Reap the rest of the group (children of the node), if any remain.
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    return proc.poll()


def wait_until(predicate, timeout: float, interval: float = 0.02) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` (s) passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())
