"""The controller's answering rules, in process (no ROS): car_control.command_policy.CommandPolicy.

A counting law (``v1`` = number of calls since its last reset, ``v2`` = t) shows every call, every
reset and every cached answer; a fake wall clock drives the reference hold.
"""
from __future__ import annotations

import math

import pytest

from car_common.bounds import Bounds
from car_common.frames import yaw_to_quaternion
from car_control.command_policy import STAMP_RESTART_NS, Command, CommandPolicy
from car_control.reference.kinds import ReferenceKind
from car_control.strategies.base import Strategy, StrategyOutput

TIMEOUT_S = 1.0
HOME = (0.0, 0.0, 0.0, 0.0)
MS = 1_000_000


class Counting(Strategy):
    """v1 = calls since the last reset, v2 = t; ``fail_above`` x: raise; ``v1_scale``: saturate."""

    name = "counting"
    _reference_kind = ReferenceKind.TRAJECTORY

    def reset(self) -> None:
        self.calls = 0
        self.resets = getattr(self, "resets", -1) + 1

    def command(self, t, state, reference):
        if state[0] > 10.0:
            raise RuntimeError("law exploded")
        self.calls += 1
        return StrategyOutput(float(self.calls) * (100.0 if state[1] > 5.0 else 1.0), t, {"calls": float(self.calls)})


class ToGoal(Strategy):
    name = "to_goal"
    _reference_kind = ReferenceKind.GOAL

    def command(self, t, state, goal):
        return StrategyOutput(-7.0, 0.0)


class Trajectory:
    """The only thing the rules read of a trajectory: its end (and whether it came with a spec)."""

    def __init__(self, end_s: float, spec: dict | None = None):
        self.end_time_ns = int(round(end_s * 1e9))
        if spec is not None:
            self.spec = spec


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def policy(lockstep: bool = True, **kwargs):
    clock = Clock()
    law = Counting(1.0)
    logs: list[tuple[str, str]] = []
    p = CommandPolicy(law, Bounds(), TIMEOUT_S, state_timeout_s=0.5, lockstep=lockstep, clock=clock,
                      log=lambda level, text: logs.append((level, text)), **kwargs)
    return p, law, clock, logs


def values(cmd: Command | None) -> tuple[float, float, str]:
    assert cmd is not None
    return cmd.drive_velocity, cmd.steering_rate, cmd.reason


# --------------------------------------------------------------------------- hold
def test_a_state_without_its_reference_is_held_then_answered_when_the_reference_arrives():
    p, law, clock, _ = policy()
    assert p.on_state(1000 * MS, HOME) is None          # held: no command, no call
    clock.now += 0.9 * TIMEOUT_S
    assert p.on_tick() is None                          # the wait is not over
    assert law.calls == 0 and p.held == (1000 * MS, HOME)
    cmd = p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    assert values(cmd) == (1.0, 1.0, "")                # the held state, answered by the law
    assert p.held is None and p.zero_reasons == {}


def test_a_held_state_gets_a_zero_command_once_the_wall_clock_wait_is_over():
    p, law, clock, _ = policy()
    assert p.on_state(1000 * MS, HOME) is None
    clock.now += TIMEOUT_S
    assert values(p.on_tick()) == (0.0, 0.0, "no_reference")
    assert p.on_tick() is None                                            # answered once
    assert values(p.on_state(1001 * MS, HOME)) == (0.0, 0.0, "no_reference")   # no more holding
    assert p.zero_reasons["no_reference"] == 2 and law.calls == 0
    assert p.missing_for_s() == pytest.approx(TIMEOUT_S)


def test_a_reference_of_another_kind_releases_nothing():
    p, _, _, _ = policy()
    p.on_state(1000 * MS, HOME)
    assert p.on_reference(ReferenceKind.GOAL, object()) is None
    assert p.held is not None


def test_a_planners_head_is_held_until_its_spec_arrives_or_the_wait_ends():
    p, law, clock, _ = policy()
    assert p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(0.5), spec_expected=True) is None
    assert p.on_state(1000 * MS, HOME) is None              # only the head: held
    cmd = p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0, spec={"curve": "line"}))
    assert values(cmd) == (1.0, 1.0, "")                    # answered from the whole reference
    p2, _, clock2, _ = policy()
    p2.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0), spec_expected=True)
    assert p2.on_state(1000 * MS, HOME) is None
    clock2.now += TIMEOUT_S
    assert values(p2.on_tick()) == (1.0, 1.0, "")           # the wait is over: the head it has
    assert p2.counts["answered_from_head"] == 1


def test_a_switch_answers_a_held_state_with_the_new_strategy():
    p, law, _, _ = policy()
    assert p.on_state(1000 * MS, HOME) is None
    p.on_reference(ReferenceKind.GOAL, object())
    assert values(p.switch(ToGoal(1.0))) == (-7.0, 0.0, "")
    assert p.kind is ReferenceKind.GOAL and law.calls == 0


# --------------------------------------------------------------------------- zero commands
def test_every_zero_command_is_counted_by_its_reason():
    p, law, clock, _ = policy(decode=lambda payload: (None, "zero quaternion") if payload == "bad" else (payload, ""))
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    assert values(p.on_state(1 * MS, "bad")) == (0.0, 0.0, "bad_state")
    assert p.dropped["state"] == 1 and "zero quaternion" in p.last_drop_reason
    assert values(p.on_state(2 * MS, (2000.0, 0.0, 0.0, 0.0))) == (0.0, 0.0, "refused_state")
    assert p.dropped["state_workspace_bound"] == 1
    assert values(p.on_state(3 * MS, (0.0, 0.0, 0.0, 1.6))) == (0.0, 0.0, "refused_state")
    assert p.dropped["state_steering_angle_bound"] == 1
    assert values(p.on_state(4 * MS, (11.0, 0.0, 0.0, 0.0))) == (0.0, 0.0, "strategy_error")
    assert p.counts["strategy_errors"] == 1 and "law exploded" in p.last_error
    assert values(p.on_state(5 * MS, HOME)) == (1.0, 0.005, "")
    assert p.zero_now == "" and p.last_zero_reason == "strategy_error"
    assert dict(p.zero_reasons) == {"bad_state": 1, "refused_state": 2, "strategy_error": 1}
    assert p.counts["commands"] == 5 and p.counts["strategy_calls"] == 2
    # a towing car's state with a non-finite trailer heading is refused and counted as well
    assert values(p.on_state(6 * MS, (*HOME, math.nan))) == (0.0, 0.0, "refused_state")
    assert p.dropped["state_non_finite"] == 1


def test_a_refused_state_resets_the_strategy():
    p, law, _, _ = policy()
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    p.on_state(1 * MS, HOME)
    p.on_state(2 * MS, HOME)
    assert law.calls == 2
    p.on_state(3 * MS, (0.0, 0.0, 0.0, math.nan))
    assert values(p.on_state(4 * MS, HOME))[0] == 1.0      # answered as a fresh strategy answers


def test_a_non_finite_command_past_safe_command_is_a_zero_command():
    class Broken(Counting):
        def safe_command(self, t, state, reference, bounds=None):
            return StrategyOutput(math.nan, 0.0)

    p = CommandPolicy(Broken(1.0), Bounds(), TIMEOUT_S)
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    assert values(p.on_state(1 * MS, HOME)) == (0.0, 0.0, "non_finite_command")


def test_a_trajectory_is_stale_after_its_end_plus_the_timeout():
    p, law, _, _ = policy()
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(3.0))
    assert values(p.on_state(4000 * MS, HOME)) == (1.0, 4.0, "")             # t = end + timeout: still used
    assert values(p.on_state(4001 * MS, HOME)) == (0.0, 0.0, "reference_stale")
    assert p.zero_now == "reference_stale" and law.calls == 1
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))               # a longer one: in use again
    assert values(p.on_state(4002 * MS, HOME)) == (2.0, 4002 * MS * 1e-9, "")


def test_saturation_is_counted_and_logged_once():
    p, _, _, logs = policy()
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    for k in range(1, 4):
        assert values(p.on_state(k * MS, (0.0, 6.0, 0.0, 0.0)))[0] == 50.0   # 100 m/s clipped to 50
    assert p.counts["saturated_commands"] == 3 and p.saturations["speed_bound"] == 3
    assert p.guard_counts["saturated_speed_bound"] == 3 and p.guard_first_ns["saturated_speed_bound"] == 1 * MS
    assert [level for level, text in logs if "saturated" in text] == ["warning"]


# --------------------------------------------------------------------------- stamps
def test_an_answered_stamp_gets_its_cached_command_without_calling_the_strategy():
    p, law, _, _ = policy()
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    first = p.on_state(1000 * MS, HOME)
    again = p.on_state(1000 * MS, (1.0, 0.0, 0.0, 0.0))   # the simulator re-publishes the state it waits on
    assert again is first and law.calls == 1
    assert p.counts["resent"] == 1 and p.counts["commands"] == 1 and p.counts["states"] == 2
    assert values(p.on_state(1001 * MS, HOME))[0] == 2.0   # not 3: no call for the duplicate
    zero = p.on_state(1002 * MS, (2000.0, 0.0, 0.0, 0.0))
    assert p.on_state(1002 * MS, HOME) is zero             # a zero answer is cached too


def test_a_stamp_regression_is_a_new_run_and_resets_the_strategy():
    p, law, _, _ = policy()
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    assert [values(p.on_state(s * MS, HOME))[0] for s in (1000, 1001, 1002)] == [1.0, 2.0, 3.0]
    assert values(p.on_state(500 * MS, HOME)) == (1.0, 0.5, "")
    assert p.counts["stamp_regressions"] == 1 and law.resets == 1


def test_initialpose_resets_the_strategy_and_the_next_state_is_answered_anew():
    p, law, _, _ = policy()
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    p.on_state(1000 * MS, HOME)
    p.on_state(1001 * MS, HOME)
    qx, qy, qz, qw = yaw_to_quaternion(0.5)
    assert p.on_initial_pose(3.0, 4.0, qx, qy, qz, qw) == ""
    assert p.counts["initialpose_resets"] == 1 and law.resets == 1
    again = p.on_state(1001 * MS, HOME)         # the same stamp: answered anew, not from the cache
    assert values(again)[0] == 1.0 and p.counts["resent"] == 0


@pytest.mark.parametrize("pose,reason", [((2000.0, 0.0, 0.0, 0.0, 0.0, 1.0), "workspace_bound"),
                                         ((math.nan, 0.0, 0.0, 0.0, 0.0, 1.0), "malformed"),
                                         ((0.0, 0.0, 0.0, 0.0, 0.0, 0.0), "malformed")])
def test_a_refused_initialpose_is_dropped_and_resets_nothing(pose, reason):
    p, law, _, _ = policy()
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    first = p.on_state(1000 * MS, HOME)
    assert p.on_initial_pose(*pose) == reason
    assert p.dropped[f"initialpose_{reason}"] == 1 and p.counts["initialpose_resets"] == 0
    assert p.on_state(1000 * MS, HOME) is first and law.resets == 0


def test_the_first_state_is_answered_at_the_current_sim_time_and_noted():
    p, _, _, logs = policy()
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(100.0))
    assert values(p.on_state(42_000 * MS, HOME)) == (1.0, 42.0, "")   # late join: t = stamp, no replay
    assert p.first_state_ns == 42_000 * MS
    assert logs[0][0] == "info" and "t=42.000000" in logs[0][1]


# --------------------------------------------------------------------------- realtime
def test_realtime_answers_the_newest_state_once():
    p, law, _, _ = policy(lockstep=False)
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(100.0))
    assert p.on_tick(0) is None                               # before the first state: nothing
    for s in (1000, 1001, 1002, 999):                          # a backlog, then an older straggler
        assert p.on_state(s * MS, HOME) is None
    assert values(p.answer_latest()) == (1.0, 1002 * MS * 1e-9, "")   # the newest only
    assert p.answer_latest() is None and law.calls == 1
    assert p.on_tick(1100 * MS) is None                       # fresh, already answered
    restart = 1002 * MS - STAMP_RESTART_NS - 1
    p.on_state(restart, HOME)                                 # far older: a new run replaces it
    assert p.latest[0] == restart
    assert values(p.on_tick(restart))[0] == 1.0 and p.counts["stamp_regressions"] == 1


def test_realtime_a_state_older_than_the_state_timeout_gives_a_zero_command_stamped_now():
    p, _, _, _ = policy(lockstep=False)
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(100.0))
    p.on_state(1000 * MS, HOME)
    p.answer_latest()
    assert values(p.on_tick(1501 * MS)) == (0.0, 0.0, "stale_state")
    assert p.on_tick(1501 * MS).stamp_ns == 1501 * MS
    assert p.zero_reasons["stale_state"] == 2 and p.last_stamp == 1000 * MS   # not cached


def test_a_reference_timeout_change_takes_effect():
    p, _, clock, _ = policy()
    p.on_state(1000 * MS, HOME)
    p.reference_timeout_s = 5.0
    clock.now += 2.0
    assert p.on_tick() is None
    clock.now += 3.0
    assert values(p.on_tick()) == (0.0, 0.0, "no_reference")


def test_a_failing_log_never_stops_the_answering():
    def broken_log(level, text):
        raise ValueError("Logger severity cannot be changed between calls.")

    p = CommandPolicy(Counting(1.0), Bounds(), TIMEOUT_S, log=broken_log)
    p.on_reference(ReferenceKind.TRAJECTORY, Trajectory(10.0))
    assert values(p.on_state(1 * MS, HOME)) == (1.0, 1 * MS * 1e-9, "")                  # the first-state note
    assert values(p.on_state(2 * MS, (11.0, 0.0, 0.0, 0.0))) == (0.0, 0.0, "strategy_error")   # the error note
