"""Where the processes of a run execute: CPU affinity and scheduling policy (Linux; pure Python).

A lockstep step is strictly sequential: the simulator publishes the state, the controller answers,
the simulator integrates. Only one process of the loop has work at any moment. With default
scheduling, every hand-over wakes a thread on another core: about 80 µs per message on the
2-core VM this project is built on. On one core with the default policy, a woken reader
preempts the publisher before its second message is out (the controller needs both ``odom`` and
``joint_states``, so it wakes twice per step).

``lockstep`` placement therefore puts the loop's processes (simulator, controller, planner) on one
core with ``SCHED_BATCH``: the normal fair scheduler, except that a batch task woken up does not
preempt the one running. The simulator gets both state messages out before the controller runs,
and each hand-over stays on one core. The recorder only listens, so it gets the other cores (if
there are any), also ``SCHED_BATCH``. Neither setting needs privileges, and neither changes a
number of the run (lockstep is deterministic; the tests compare placed and unplaced runs).

Realtime runs keep default scheduling: ``SCHED_BATCH`` delays wake-ups, and wake-up latency is
what a realtime loop needs most.

The same placement in a ROS launch file, on an N-CPU machine: ``prefix='taskset -c <N-1> chrt -b 0'``
on the simulator, controller and planner, and ``prefix='taskset -c 0-<N-2> chrt -b 0'`` on the
recorder.
"""
from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from typing import Mapping, Sequence

#: Processes of the lockstep loop itself (one step passes through each in turn).
LOOP_ROLES = ("simulator", "controller", "planner")
#: Processes that only listen to the loop.
LISTENER_ROLES = ("recorder",)
#: ``--placement`` choices.
PLACEMENTS = ("auto", "none")


@dataclass(frozen=True)
class Placement:
    """CPUs a process may run on (None: leave as is) and whether it runs ``SCHED_BATCH``."""

    cpus: frozenset[int] | None
    batch: bool

    def where(self) -> str:
        """E.g. ``CPU 1, SCHED_BATCH``."""
        cpus = "any CPU" if self.cpus is None else "CPU " + ",".join(str(c) for c in sorted(self.cpus))
        return f"{cpus}, {'SCHED_BATCH' if self.batch else 'default policy'}"


def supported() -> bool:
    """True where CPU affinity and ``SCHED_BATCH`` can be set (Linux)."""
    return all(hasattr(os, name) for name in ("sched_setaffinity", "sched_getaffinity", "sched_setscheduler",
                                             "SCHED_BATCH"))


def lockstep_placement(available_cpus: Sequence[int]) -> dict[str, Placement]:
    """Placement of each role for a lockstep run on ``available_cpus`` (at least one).

    The loop gets the highest-numbered CPU (CPU 0 takes most device interrupts); the listeners
    get every other CPU, or share the loop's CPU on a one-CPU machine.
    """
    cpus = sorted(set(int(c) for c in available_cpus))
    if not cpus:
        raise ValueError("available_cpus is empty")
    loop = frozenset(cpus[-1:])
    listeners = frozenset(cpus[:-1]) or loop
    placement = {role: Placement(loop, True) for role in LOOP_ROLES}
    placement.update({role: Placement(listeners, True) for role in LISTENER_ROLES})
    return placement


def plan(choice: str, mode: str, available_cpus: Sequence[int] | None = None) -> dict[str, Placement]:
    """The placement ``car run`` applies: ``auto`` is :func:`lockstep_placement` in lockstep mode
    on Linux, and nothing otherwise; ``none`` is nothing. Roles absent from the result are left as is."""
    if choice not in PLACEMENTS:
        raise ValueError(f"placement must be one of {', '.join(PLACEMENTS)}, got {choice!r}")
    if choice == "none" or mode != "lockstep" or not supported():
        return {}
    if available_cpus is None:
        available_cpus = sorted(os.sched_getaffinity(0))
    return lockstep_placement(available_cpus)


#: What the launcher writes on stderr (the process's log) when it could not place the process.
NOT_APPLIED = "placement not applied:"

# Sets the CPUs and the policy on itself, then becomes the real command: both survive exec and are
# inherited by every thread the program starts, so there is no moment the program runs unplaced.
_LAUNCHER = """
import json, os, sys
spec, cmd = json.loads(sys.argv[1]), sys.argv[2:]
try:
    if spec["cpus"]:
        os.sched_setaffinity(0, spec["cpus"])
    if spec["batch"]:
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
except OSError as exc:
    print(f"%s {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
os.execvp(cmd[0], cmd)
""" % NOT_APPLIED


def placed_command(cmd: Sequence[str], placement: Placement | None) -> list[str]:
    """``cmd`` behind a small launcher that places it from its first instruction.

    If the placement cannot be set, the launcher writes :data:`NOT_APPLIED` and the reason on
    stderr and runs ``cmd`` anyway: a placement is a speed-up, never a requirement.
    """
    if placement is None or not supported():
        return list(cmd)
    spec = {"cpus": sorted(placement.cpus) if placement.cpus is not None else [], "batch": placement.batch}
    return [sys.executable, "-I", "-S", "-c", _LAUNCHER, json.dumps(spec), *cmd]


def problems_in_log(text: str) -> list[str]:
    """The launcher's reasons, from a process log, for a placement it could not apply."""
    return [line.split(NOT_APPLIED, 1)[1].strip() for line in text.splitlines() if NOT_APPLIED in line]


def describe(placement: Mapping[str, Placement]) -> str:
    """One line for logs: which role runs where."""
    if not placement:
        return "default scheduling"
    groups: dict[str, list[str]] = {}
    for role, p in placement.items():
        groups.setdefault(p.where(), []).append(role)
    return "; ".join(f"{', '.join(roles)} on {where}" for where, roles in groups.items())
