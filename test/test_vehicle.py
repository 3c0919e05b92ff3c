"""The simulated car's actuator chain and sensing."""
import math

import pytest

from car_common.types import DriveCommand
from car_sim.vehicle import ActuatorOptions, NoiseOptions, Vehicle, VehicleConfig, realistic


def drive(vehicle, command, steps, period=0.01):
    for _ in range(steps):
        vehicle.step(command, period)
    return vehicle.state


def test_ideal_defaults_follow_the_model_exactly():
    v = Vehicle(VehicleConfig(wheelbase=1.0), (0, 0, 0, 0.4))
    x, y, th, ph = drive(v, DriveCommand(1.0, 0.0), 100)
    r = 1.0 / math.tan(0.4)
    assert math.hypot(x, y - r) == pytest.approx(r, abs=1e-12)


def test_steering_angle_and_rate_limits():
    cfg = VehicleConfig(actuators=ActuatorOptions(steering_angle_limit=0.5, steering_rate_limit=0.2))
    v = Vehicle(cfg, (0, 0, 0, 0))
    drive(v, DriveCommand(1.0, 1.0), 100)  # 1 s at the 0.2 rad/s limit
    assert v.state[3] == pytest.approx(0.2, abs=1e-12)
    drive(v, DriveCommand(1.0, 1.0), 400)
    assert v.state[3] == pytest.approx(0.5, abs=1e-12)


def test_speed_limit():
    v = Vehicle(VehicleConfig(actuators=ActuatorOptions(speed_limit=0.5)), (0, 0, 0, 0))
    drive(v, DriveCommand(3.0, 0.0), 100)
    assert v.state[0] == pytest.approx(0.5, abs=1e-12)


def test_first_order_steering_lag():
    tau = 0.1
    v = Vehicle(VehicleConfig(actuators=ActuatorOptions(steering_time_constant=tau)), (0, 0, 0, 0))
    drive(v, DriveCommand(0.0, 0.0, steering_angle=0.3), 10, period=0.01)  # 0.1 s = one time constant
    assert v.state[3] == pytest.approx(0.3 * (1 - math.exp(-1.0)), rel=1e-3)


def test_command_delay_in_periods():
    v = Vehicle(VehicleConfig(actuators=ActuatorOptions(command_delay=0.03)), (0, 0, 0, 0))
    drive(v, DriveCommand(1.0, 0.0), 3)
    assert v.state[0] == 0.0
    drive(v, DriveCommand(1.0, 0.0), 1)
    assert v.state[0] == pytest.approx(0.01)


def test_seeded_noise_is_reproducible_and_off_by_default():
    cfg = VehicleConfig(noise=NoiseOptions(position_std=0.01, seed=7))
    a = [Vehicle(cfg, (0, 0, 0, 0)).measure().x for _ in range(2)]
    assert a[0] == a[1] != 0.0
    assert Vehicle(VehicleConfig(), (1, 2, 3, 0.1)).measure().x == 1.0


def test_realistic_profile_turns_everything_on():
    cfg = realistic(VehicleConfig())
    assert cfg.actuators.steering_angle_limit < math.pi / 2
    assert cfg.actuators.steering_time_constant > 0 and cfg.noise.position_std > 0


@pytest.mark.parametrize("field,value", [("wheelbase", 0.0), ("wheelbase", math.nan), ("substeps", 0)])
def test_invalid_config_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        Vehicle(VehicleConfig(**{field: value}), (0, 0, 0, 0))


def test_non_finite_initial_state_refused():
    with pytest.raises(ValueError, match="initial_state"):
        Vehicle(VehicleConfig(), (0, math.inf, 0, 0))


def test_steering_singularity_of_the_model_is_guarded_and_reported():
    from car_sim.vehicle import PHYSICAL_STEERING_LIMIT

    v = Vehicle(VehicleConfig(), (0, 0, 0, 1.5))
    drive(v, DriveCommand(1.0, 5.0), 100)  # steers into phi = pi/2, where tan(phi) is unbounded
    assert v.state[3] == pytest.approx(PHYSICAL_STEERING_LIMIT)
    assert all(math.isfinite(x) for x in v.state) and v.guards["steering_singularity"] > 0


def test_an_overflowing_command_never_reaches_the_state():
    v = Vehicle(VehicleConfig(), (0, 0, 0, 0.0))
    for _ in range(3):
        v.step(DriveCommand(1e308, 0.0), 10.0)  # 1e309 m: overflows to inf
    assert all(math.isfinite(x) for x in v.state) and v.guards["non_finite_state"] > 0
    assert all(math.isfinite(x) for x in (v.measure().x, v.measure().yaw_rate))


def test_steering_for_yaw_rate_inverts_the_model():
    from car_sim.models import rear_drive
    from car_sim.vehicle import steering_for_yaw_rate

    phi = steering_for_yaw_rate(2.0, 0.5, 1.2)
    assert rear_drive(0, 0, 0, phi, 2.0, 0.0, 1.2)[2] == pytest.approx(0.5)
    assert steering_for_yaw_rate(0.0, 0.5, 1.2) is None
