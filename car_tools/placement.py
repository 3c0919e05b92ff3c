"""Where the processes of a run execute: CPU affinity and scheduling policy (Linux; pure Python).

A lockstep step is strictly sequential: the simulator publishes the state, the controller answers,
the simulator integrates. Only one process of the loop has work at any moment. With default
scheduling on a small machine, every hand-over wakes a thread on the other core, and a woken
reader preempts the publisher before its second message is out (the controller needs both
``odom`` and ``joint_states``, so it wakes twice per step). On the 2-core VM this project is built
on, `car bench` measured these wake-ups at about 80 µs per message.

``lockstep`` placement therefore puts the loop's processes (simulator, controller, planner) on one
core with ``SCHED_BATCH``, which keeps the normal fair scheduler but disables wake-up preemption:
each process runs until it blocks, then the next one runs on the same core. The recorder only
listens, so it gets the other cores (if there are any), also ``SCHED_BATCH``. Neither setting
needs privileges, and neither changes a number of the run (lockstep is deterministic).

Realtime runs keep default scheduling: ``SCHED_BATCH`` delays wake-ups, and wake-up latency is
what a realtime loop needs most.

The same placement for a ROS launch file: ``prefix='taskset -c 1 chrt -b 0'`` on the loop's nodes.
"""
from __future__ import annotations

import os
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

    def describe(self) -> str:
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


def apply(pid: int, placement: Placement) -> str | None:
    """Apply ``placement`` to every thread of process ``pid``; threads it starts later inherit it.

    Returns None, or a one-line reason it could not be applied (the run goes on unplaced: a
    placement is a speed-up, never a requirement).
    """
    if not supported():
        return "CPU placement is not supported on this system"
    try:
        threads = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
    except OSError:
        threads = [pid]
    try:
        for tid in threads:
            if placement.cpus is not None:
                os.sched_setaffinity(tid, placement.cpus)
            if placement.batch:
                os.sched_setscheduler(tid, os.SCHED_BATCH, os.sched_param(0))
    except ProcessLookupError:
        return f"process {pid} is gone"
    except OSError as exc:
        return f"{type(exc).__name__}: {exc}"
    return None


def describe(placement: Mapping[str, Placement]) -> str:
    """One line for logs: which role runs where."""
    if not placement:
        return "default scheduling"
    groups: dict[str, list[str]] = {}
    for role, p in placement.items():
        groups.setdefault(p.describe(), []).append(role)
    return "; ".join(f"{', '.join(roles)} on {where}" for where, roles in groups.items())
