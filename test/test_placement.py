"""CPU placement of a run's processes (car_tools/placement.py, and ProcessGroup applying it)."""
import os
import subprocess
import sys

import pytest

from car_tools import placement
from car_tools.placement import LISTENER_ROLES, LOOP_ROLES, Placement, lockstep_placement, plan
from car_tools.processes import ProcessGroup

needs_linux = pytest.mark.skipif(not placement.supported(), reason="no CPU affinity / SCHED_BATCH here")


def test_lockstep_loop_shares_the_last_cpu_and_the_recorder_gets_the_others():
    p = lockstep_placement([0, 1])
    for role in LOOP_ROLES:
        assert p[role] == Placement(frozenset({1}), True)
    for role in LISTENER_ROLES:
        assert p[role] == Placement(frozenset({0}), True)
    p = lockstep_placement([7, 2, 5])
    assert p["simulator"].cpus == frozenset({7})
    assert p["recorder"].cpus == frozenset({2, 5})


def test_one_cpu_is_shared_by_everything():
    p = lockstep_placement([3])
    assert {q.cpus for q in p.values()} == {frozenset({3})}


def test_no_cpus_is_refused():
    with pytest.raises(ValueError, match="empty"):
        lockstep_placement([])


def test_realtime_and_none_leave_scheduling_alone():
    assert plan("none", "lockstep", [0, 1]) == {}
    assert plan("auto", "realtime", [0, 1]) == {}


@needs_linux
def test_auto_in_lockstep_places_every_role():
    assert set(plan("auto", "lockstep", [0, 1])) == set(LOOP_ROLES) | set(LISTENER_ROLES)


def test_unknown_placement_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="auto, none"):
        plan("fastest", "lockstep")


def test_describe_groups_roles_by_where_they_run():
    text = placement.describe(lockstep_placement([0, 1]))
    assert "simulator, controller, planner on CPU 1, SCHED_BATCH" in text
    assert "recorder on CPU 0, SCHED_BATCH" in text
    assert placement.describe({}) == "default scheduling"


# A child that starts a thread only after the parent has placed it, and reports where that
# thread runs: placement must reach threads created later (Fast DDS starts its own).
CHILD = r"""
import os, sys, threading, time
time.sleep(0.5)
out = {}
def report():
    tid = threading.get_native_id()
    out["cpus"] = sorted(os.sched_getaffinity(tid))
    out["policy"] = os.sched_getscheduler(tid)
t = threading.Thread(target=report)
t.start(); t.join()
print(out["cpus"], out["policy"], os.sched_getscheduler(0) , flush=True)
"""


@needs_linux
def test_process_group_places_a_process_and_the_threads_it_starts_later(tmp_path):
    cpu = max(os.sched_getaffinity(0))
    where = Placement(frozenset({cpu}), True)
    with ProcessGroup(dict(os.environ), log_dir=tmp_path, placement={"child": where}) as group:
        proc = group.start("child", [sys.executable, "-c", CHILD])
        assert group.placement_warnings == []
        assert os.sched_getaffinity(proc.pid) == {cpu}
        assert os.sched_getscheduler(proc.pid) == os.SCHED_BATCH
        proc.wait(20)
    cpus, thread_policy, main_policy = (tmp_path / "child.log").read_text().strip().rsplit(" ", 2)
    assert cpus == str([cpu])
    assert int(thread_policy) == int(main_policy) == os.SCHED_BATCH


@needs_linux
def test_a_process_not_named_in_the_placement_is_left_alone(tmp_path):
    where = Placement(frozenset({max(os.sched_getaffinity(0))}), True)
    with ProcessGroup(dict(os.environ), log_dir=tmp_path, placement={"other": where}) as group:
        proc = group.start("child", [sys.executable, "-c", "import time; time.sleep(5)"])
        assert os.sched_getaffinity(proc.pid) == os.sched_getaffinity(0)
        assert os.sched_getscheduler(proc.pid) == os.sched_getscheduler(0)


@needs_linux
def test_a_placement_that_cannot_be_applied_is_reported_not_raised():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait(20)
    assert placement.apply(proc.pid, Placement(frozenset({0}), True)) is not None  # reaped: gone


@needs_linux
def test_an_impossible_cpu_is_reported_not_raised():
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(5)"])
    try:
        problem = placement.apply(proc.pid, Placement(frozenset({4095}), False))
        assert problem is not None and "Error" in problem
    finally:
        proc.kill()
        proc.wait()
