"""CPU placement of a run's processes (car_tools/placement.py, and ProcessGroup applying it)."""
import os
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


# A child that reports where its main thread runs, where a thread started at once runs, and
# where a thread started half a second later runs: the placement must hold from the program's
# first instruction, for every thread (Fast DDS starts its own).
CHILD = r"""
import os, threading, time
def report(out):
    tid = threading.get_native_id()
    cpus = ",".join(str(c) for c in sorted(os.sched_getaffinity(tid)))
    out.append(f"{cpus}|{os.sched_getscheduler(tid)}")
out = []
report(out)
t = threading.Thread(target=report, args=(out,)); t.start(); t.join()
time.sleep(0.5)
t = threading.Thread(target=report, args=(out,)); t.start(); t.join()
print(" ".join(out), flush=True)
"""


@needs_linux
def test_process_group_places_a_process_and_every_thread_it_starts(tmp_path):
    cpu = max(os.sched_getaffinity(0))
    placement = {"child": Placement(frozenset({cpu}), True)}
    with ProcessGroup(dict(os.environ), log_dir=tmp_path, placement=placement) as group:
        proc = group.start("child", [sys.executable, "-c", CHILD])
        assert proc.wait(20) == 0
        assert group.placement_problems() == []
    reports = (tmp_path / "child.log").read_text().split()
    assert reports == [f"{cpu}|{os.SCHED_BATCH}"] * 3


@needs_linux
def test_a_process_not_named_in_the_placement_is_left_alone(tmp_path):
    where = Placement(frozenset({max(os.sched_getaffinity(0))}), True)
    with ProcessGroup(dict(os.environ), log_dir=tmp_path, placement={"other": where}) as group:
        proc = group.start("child", [sys.executable, "-c", CHILD])
        assert proc.wait(20) == 0
    here = ",".join(str(c) for c in sorted(os.sched_getaffinity(0))) + f"|{os.sched_getscheduler(0)}"
    assert (tmp_path / "child.log").read_text().split() == [here] * 3


@needs_linux
def test_a_placement_that_cannot_be_applied_is_reported_and_the_program_still_runs(tmp_path):
    impossible = Placement(frozenset({4095}), True)  # no such CPU
    with ProcessGroup(dict(os.environ), log_dir=tmp_path, placement={"child": impossible}) as group:
        proc = group.start("child", [sys.executable, "-c", "print('ran', flush=True)"])
        assert proc.wait(20) == 0
        problems = group.placement_problems()
    assert len(problems) == 1 and problems[0].startswith("child: OSError")
    assert "ran" in (tmp_path / "child.log").read_text()


def test_unplaced_commands_are_unchanged():
    assert placement.placed_command(["simulator", "--help"], None) == ["simulator", "--help"]


def test_problems_are_read_from_the_launchers_lines_only():
    log = f"[INFO] starting\n{placement.NOT_APPLIED} PermissionError: no\nplacement is fine\n"
    assert placement.problems_in_log(log) == ["PermissionError: no"]
