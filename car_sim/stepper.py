"""The simulator's clock and command handling, independent of ROS (pure).

The simulator owns time (design.md, "Time and stepping"). Time is an integer number of
nanoseconds, ``time_ns = k * period_ns``, so stamps compare exactly across processes.

- ``lockstep``: the state at t_k is published; only a command stamped t_k advances the car to
  t_k+1 (deterministic).
- ``realtime``: a wall-clock timer advances one period per tick with the latest command
  (zero-order hold); a command older than ``cmd_timeout`` stops the car (v1 = 0, steering held).

Input guard: a command beyond the physical bounds (:mod:`car_common.bounds`: non-finite, speed,
steering rate, steering-angle set-point) is dropped and counted by reason (``dropped[reason]``),
never integrated.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

from car_common.bounds import DEFAULT_BOUNDS, Bounds, command_problem
from car_sim.vehicle import STOP, DriveCommand, Measurement, Vehicle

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
            age = math.inf if self.command_time_ns is None else self.time_ns - self.command_time_ns
            if age > self.cmd_timeout_ns:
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
