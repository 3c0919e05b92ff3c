"""Lockstep and realtime protocols of the simulator core, without ROS."""
import math

from car_common.types import DriveCommand
from car_sim.stepper import LOCKSTEP, REALTIME, SimulatorCore
from car_sim.vehicle import Vehicle, VehicleConfig

PERIOD_NS = 10_000_000


def core(mode, timeout_ns=50_000_000):
    return SimulatorCore(Vehicle(VehicleConfig(), (0, 0, 0, 0)), PERIOD_NS, mode, timeout_ns)


def test_lockstep_accepts_only_the_command_for_the_current_state():
    c = core(LOCKSTEP)
    assert not c.submit(DriveCommand(1.0, 0.0), PERIOD_NS)  # future
    assert c.submit(DriveCommand(1.0, 0.0), 0)
    assert not c.submit(DriveCommand(1.0, 0.0), 0)          # duplicate
    assert c.ready_to_step
    c.advance()
    assert c.time_ns == PERIOD_NS and not c.ready_to_step
    assert not c.submit(DriveCommand(1.0, 0.0), 0)          # stale
    assert dict(c.dropped) == {"future_stamp": 1, "duplicate": 1, "stale_stamp": 1}


def test_non_finite_command_dropped_and_counted():
    c = core(REALTIME)
    assert not c.submit(DriveCommand(math.nan, 0.0), 0)
    assert not c.submit(DriveCommand(1.0, math.inf), 0)
    assert c.dropped["non_finite"] == 2 and c.accepted == 0


def test_realtime_watchdog_stops_the_car_when_commands_age():
    c = core(REALTIME, timeout_ns=30_000_000)
    c.submit(DriveCommand(1.0, 0.0), 0)
    for _ in range(3):
        c.advance()
    x_moving = c.vehicle.state[0]
    assert x_moving > 0 and not c.watchdog.stopped
    for _ in range(5):
        c.advance()
    assert c.watchdog.stopped and c.watchdog.trips == 1
    x_stopped = c.vehicle.state[0]
    c.advance()
    assert c.vehicle.state[0] == x_stopped
    # The command was held for exactly cmd_timeout (3 periods of 10 ms), never beyond.
    assert x_stopped == x_moving
    c.submit(DriveCommand(1.0, 0.0), c.time_ns)
    c.advance()
    assert not c.watchdog.stopped and c.vehicle.state[0] > x_stopped


# -- realtime scheduling and statistics (pure) -----------------------------------------------------
from car_sim.stepper import TickClock, TickStats, WakeMargin  # noqa: E402


def test_tick_clock_keeps_the_phase_when_a_little_late():
    clock = TickClock(0.001, 10.0)
    assert not clock.due(9.9995) and clock.due(10.0)
    clock.ticked(10.0004)               # late by less than a period: the next deadline keeps the phase
    assert clock.next_s == 10.001 and clock.overruns == 0


def test_tick_clock_skips_missed_ticks_after_a_stall_instead_of_bursting():
    clock = TickClock(0.001, 10.0)
    clock.ticked(10.0)
    clock.ticked(11.0005)               # stalled ~1 s (SIGSTOP): one overrun, ~999 ticks skipped
    assert clock.overruns == 1 and clock.skipped_ticks == 999
    assert clock.next_s == 11.0015      # one period after now: no catch-up burst
    assert not clock.due(11.001)
    assert clock.max_late_s > 0.999


def test_tick_stats_use_bounded_memory_and_give_rate_and_jitter():
    stats = TickStats(0.001, warmup_s=1.0)
    size = len(stats.bins)
    t = 0.0
    for k in range(300_000):            # 5 minutes at 1 kHz
        t += 0.001 + (0.0002 if k % 100 == 0 else 0.0)  # 1 % of the periods 0.2 ms long
        stats.add(t)
    assert len(stats.bins) == size and not any(isinstance(v, list) and v is not stats.bins
                                               for v in vars(stats).values())
    assert stats.count < 300_000        # the first second was left out
    assert abs(stats.rate_hz() - 1 / 0.001002) < 1.0
    assert stats.quantile_s(0.5) <= 2e-6
    assert 1.9e-4 <= stats.max_error_s <= 2.1e-4 and stats.quantile_s(0.999) == stats.max_error_s


def test_tick_stats_overflow_reports_the_maximum():
    stats = TickStats(0.01, warmup_s=0.0, range_s=0.001)
    for t in (0.0, 0.01, 0.02, 1.02):   # one 1 s gap, beyond the histogram
        stats.add(t)
    assert stats.quantile_s(0.99) == stats.max_error_s == 1.02 - 0.02 - 0.01


def test_wake_margin_follows_the_wake_up_lateness_within_bounds():
    margin = WakeMargin(initial_s=0.0002, quantile=0.9, low_s=5e-5, high_s=5e-4)
    for k in range(20_000):
        margin.observe(1e-4 if k % 10 else 3e-4)   # 90 % of the waits wake 0.1 ms late
    assert 0.9e-4 <= margin.value_s <= 3.1e-4
    for _ in range(20_000):
        margin.observe(0.01)                        # a machine that wakes very late: capped
    assert margin.value_s == 5e-4


def test_realtime_period_longer_than_the_timeout_still_applies_a_fresh_command():
    c = SimulatorCore(Vehicle(VehicleConfig(), (0, 0, 0, 0)), 1_000_000_000, REALTIME, 500_000_000)  # 1 s, 0.5 s
    c.submit(DriveCommand(1.0, 0.0), 0)
    c.advance()
    assert c.vehicle.state[0] == 1.0 and not c.watchdog.stopped
    c.advance()                          # no new command: stopped
    assert c.vehicle.state[0] == 1.0 and c.watchdog.stopped
