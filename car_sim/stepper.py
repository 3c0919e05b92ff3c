"""The simulator's clock and command handling, independent of ROS (pure).

The simulator owns time (design.md, "Time and stepping"). Time is an integer number of
nanoseconds, ``time_ns = k * period_ns``, so stamps compare exactly across processes.

- ``lockstep``: the state at t_k is published; only a command stamped t_k advances the car to
  t_k+1 (deterministic).
- ``realtime``: a wall-clock timer advances one period per tick with the latest command
  (zero-order hold); a command is never held beyond ``cmd_timeout``: a period that would end
  later than that after the command is integrated with v1 = 0 (steering held).

Input guard: a command beyond the physical bounds (:mod:`car_common.bounds`: non-finite, speed,
steering rate, steering-angle set-point) is dropped and counted by reason (``dropped[reason]``),
never integrated.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

from car_common.bounds import DEFAULT_BOUNDS, Bounds, command_problem
from car_common.types import STOP, DriveCommand, Measurement
from car_sim.vehicle import Vehicle

LOCKSTEP = "lockstep"
REALTIME = "realtime"
MODES = (LOCKSTEP, REALTIME)


@dataclass
class WatchdogState:
    stopped: bool = False
    trips: int = 0


class SimulatorCore:
    """Steps a :class:`Vehicle` under the lockstep or realtime protocol."""

    def __init__(self, vehicle: Vehicle, period_ns: int, mode: str = LOCKSTEP, cmd_timeout_ns: int = 500_000_000,
                 bounds: Bounds = DEFAULT_BOUNDS):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        if period_ns <= 0:
            raise ValueError(f"control_period must be > 0 s, got {period_ns * 1e-9!r}")
        self.vehicle = vehicle
        self.bounds = bounds
        self.period_ns = int(period_ns)
        self.period = self.period_ns * 1e-9
        self.mode = mode
        self.cmd_timeout_ns = int(cmd_timeout_ns)
        self.time_ns = 0
        self.steps = 0
        self.command = STOP
        self.command_time_ns: int | None = None  # sim time at which the current command arrived
        self.awaiting_command = True
        self.dropped: Counter[str] = Counter()
        self.last_drop = ""       # the latest refusal: reason and sim time
        self.accepted = 0
        self.watchdog = WatchdogState()

    # -- commands ---------------------------------------------------------------------------
    def drop(self, reason: str) -> None:
        """Count a command that was refused (malformed, non-finite, beyond a bound, wrong stamp...)."""
        self.dropped[reason] += 1
        self.last_drop = f"{reason} at t={self.time_ns * 1e-9:.6f} s"

    def submit(self, command: DriveCommand, stamp_ns: int) -> bool:
        """Offer a command stamped ``stamp_ns``; returns True when it was accepted.

        In lockstep only a command answering the current state (``stamp_ns == time_ns``) is
        accepted, once; in realtime any command within the bounds is accepted as the latest. A
        command beyond the bounds is dropped, counted under its reason (``non_finite``,
        ``speed_bound``, ``steering_rate_bound``, ``steering_angle_bound``), never integrated.
        """
        problem = command_problem(self.bounds, command.drive_velocity, command.steering_rate, command.steering_angle)
        if problem:
            self.drop(problem)
            return False
        if self.mode == LOCKSTEP:
            if stamp_ns != self.time_ns:
                self.drop("stale_stamp" if stamp_ns < self.time_ns else "future_stamp")
                return False
            if not self.awaiting_command:
                self.drop("duplicate")
                return False
            self.awaiting_command = False
        self.command = command
        self.command_time_ns = self.time_ns
        self.accepted += 1
        return True

    @property
    def ready_to_step(self) -> bool:
        """Lockstep: the command for the current state has arrived."""
        return self.mode == REALTIME or not self.awaiting_command

    def effective_command(self) -> DriveCommand:
        """The command to hold over the next period, after the watchdog (realtime only)."""
        if self.mode == REALTIME:
            # Never hold a command beyond its timeout: the period about to be integrated must end
            # by ``command_time + cmd_timeout``, so the car has stopped (the state published with
            # v1 = 0) at most ``cmd_timeout`` plus one period after the last command. A period
            # longer than the timeout still applies a fresh command (age 0) for one period.
            age = math.inf if self.command_time_ns is None else self.time_ns - self.command_time_ns
            if age > max(self.cmd_timeout_ns - self.period_ns, 0):
                if not self.watchdog.stopped and self.command_time_ns is not None:
                    self.watchdog.trips += 1  # a command went stale (not counted before the first)
                self.watchdog.stopped = True
                return DriveCommand(0.0, 0.0)
        self.watchdog.stopped = False
        return self.command

    # -- time ---------------------------------------------------------------------------------
    def advance(self) -> None:
        """Integrate one control period and move time to the next instant."""
        self.vehicle.step(self.effective_command(), self.period)
        self.time_ns += self.period_ns
        self.steps += 1
        self.awaiting_command = True

    def measure(self) -> Measurement:
        return self.vehicle.measure()

    def reset(self, state: tuple[float, float, float, float]) -> None:
        """Teleport the car (initialpose); time goes on, the held command is cleared."""
        self.vehicle.reset(state)
        self.command = STOP
        self.command_time_ns = None


# -- realtime scheduling ----------------------------------------------------------------------
class TickClock:
    """Wall-clock deadlines of the realtime loop (pure: the caller passes ``now``, in s).

    Tick k is due at ``start + k * period``. A tick at most one period late keeps the phase (the
    next is due one period after this one's deadline); a later one (the process was stalled or
    starved) is an *overrun*: the ticks it missed are skipped, not run in a burst, and the
    schedule restarts one period after ``now``. Sim time therefore falls behind the wall clock by
    the stall instead of catching up.
    """

    def __init__(self, period_s: float, start_s: float):
        if not period_s > 0:
            raise ValueError(f"tick period must be > 0 s, got {period_s!r}")
        self.period_s = float(period_s)
        self.next_s = float(start_s)
        self.overruns = 0        # ticks that came more than one period late
        self.skipped_ticks = 0   # deadlines dropped by those overruns
        self.max_late_s = 0.0    # the worst lateness of a tick

    def due(self, now_s: float) -> bool:
        return now_s >= self.next_s

    def remaining(self, now_s: float) -> float:
        """Seconds until the next tick is due (<= 0: due)."""
        return self.next_s - now_s

    def ticked(self, now_s: float) -> float:
        """Record that the due tick ran at ``now_s``; returns how late it was (s)."""
        late = now_s - self.next_s
        self.max_late_s = max(self.max_late_s, late)
        if late > self.period_s:
            self.overruns += 1
            self.skipped_ticks += int(late // self.period_s)
            self.next_s = now_s + self.period_s
        else:
            self.next_s += self.period_s
        return late


class TickStats:
    """Streaming statistics of realtime tick times in bounded memory.

    The period error ``|interval - period|`` goes into a histogram of ``resolution_s`` bins up to
    ``range_s`` (beyond: one overflow bin and the maximum), so the memory is fixed however long
    the run. Ticks during the first ``warmup_s`` (DDS matching, first deliveries) are left out.
    """

    def __init__(self, period_s: float, warmup_s: float = 1.0, resolution_s: float = 1e-6, range_s: float = 0.05):
        self.period_s = float(period_s)
        self.warmup_s = float(warmup_s)
        self.resolution_s = float(resolution_s)
        self.bins = [0] * (int(range_s / resolution_s) + 1)  # fixed size; the last bin is the overflow
        self.first_s: float | None = None  # first tick ever
        self.start_s: float | None = None  # first tick after the warm-up
        self.last_s: float | None = None
        self.count = 0                     # ticks after the warm-up
        self.max_error_s = 0.0

    def add(self, tick_s: float) -> None:
        if self.first_s is None:
            self.first_s = tick_s
        if tick_s - self.first_s < self.warmup_s:
            return
        if self.start_s is None:
            self.start_s = tick_s
        else:
            error = abs(tick_s - self.last_s - self.period_s)
            self.max_error_s = max(self.max_error_s, error)
            self.bins[min(len(self.bins) - 1, int(error / self.resolution_s))] += 1
        self.last_s = tick_s
        self.count += 1

    def rate_hz(self) -> float:
        span = (self.last_s - self.start_s) if self.count > 1 else 0.0
        return (self.count - 1) / span if span > 0 else 0.0

    def quantile_s(self, q: float) -> float:
        """The ``q`` quantile of the period error (upper edge of its bin; the maximum if it overflowed)."""
        n = self.count - 1
        if n <= 0:
            return 0.0
        rank = min(n, max(1, math.ceil(q * n)))
        seen = 0
        for i, c in enumerate(self.bins):
            seen += c
            if seen >= rank:
                if i == len(self.bins) - 1:  # the overflow bin
                    return self.max_error_s
                return min(self.max_error_s, (i + 1) * self.resolution_s)
        return self.max_error_s


class WakeMargin:
    """How early a blocking wait must end to wake before a deadline: a streaming estimate of the
    ``quantile`` of the wake-up overshoot (how long after its timeout a wait returns), kept in
    ``[low_s, high_s]`` (pure; constant memory). The loop spins on the clock for the margin only,
    so on an idle machine it spins little, and on a loaded one as much as punctual ticks need.
    """

    def __init__(self, initial_s: float = 0.0002, quantile: float = 0.9, step_s: float = 1e-5,
                 low_s: float = 5e-5, high_s: float = 0.0005):
        self.value_s = float(initial_s)
        self.quantile = float(quantile)
        self.step_s = float(step_s)
        self.low_s, self.high_s = float(low_s), float(high_s)

    def observe(self, overshoot_s: float) -> None:
        """A wait that timed out returned ``overshoot_s`` after its timeout."""
        if overshoot_s > self.value_s:
            self.value_s += self.step_s * self.quantile
        else:
            self.value_s -= self.step_s * (1.0 - self.quantile)
        self.value_s = min(self.high_s, max(self.low_s, self.value_s))
