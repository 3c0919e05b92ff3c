"""A minimal closed loop for strategy tests: the pure Vehicle driven by a strategy, no runner."""
from car_common.types import DriveCommand
from car_sim.vehicle import Vehicle, VehicleConfig


def closed_loop(strategy, l, initial, reference, duration, dt=0.001):
    """Rows ``(t, state, output)`` of ``strategy`` driving a car of wheelbase ``l`` from ``initial``."""
    veh = Vehicle(VehicleConfig(wheelbase=l), initial)
    rows = []
    for k in range(int(round(duration / dt))):
        out = strategy.safe_command(k * dt, veh.state, reference)
        rows.append((k * dt, veh.state, out))
        veh.step(DriveCommand(out.drive_velocity, out.steering_rate), dt)
    return rows
