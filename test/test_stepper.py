"""Lockstep and realtime protocols of the simulator core, without ROS."""
import math

from car_sim.stepper import LOCKSTEP, REALTIME, SimulatorCore
from car_sim.vehicle import DriveCommand, Vehicle, VehicleConfig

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
    assert x_stopped == x_moving + 0.01  # moved exactly one more period before the timeout
    c.submit(DriveCommand(1.0, 0.0), c.time_ns)
    c.advance()
    assert not c.watchdog.stopped and c.vehicle.state[0] > x_stopped
