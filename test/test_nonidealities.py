"""Issue 11 item 1: each non-ideality of the simulated car against its closed form (pure, no ROS),
and its plumbing: scenario key, simulator parameter, ROS arguments, headless runner."""
import math
import statistics

import pytest
import yaml

from car_common.types import DriveCommand
from car_sim.actuators import GRAVITY, backlash_follow, dead_zone, understeer_wheelbase
from car_sim.sensing import quantise
from car_sim.vehicle import (
    REALISTIC_ACTUATORS,
    REALISTIC_NOISE,
    ActuatorOptions,
    NoiseOptions,
    Vehicle,
    VehicleConfig,
    realistic,
)


def drive(vehicle, command, steps, period=0.01):
    for _ in range(steps):
        vehicle.step(command, period)
    return vehicle.state


def car(**actuators):
    return Vehicle(VehicleConfig(actuators=ActuatorOptions(**actuators)), (0, 0, 0, 0))


# -- backlash -------------------------------------------------------------------------------------
def test_backlash_operator_holds_inside_the_band_and_drags_at_its_edge():
    assert backlash_follow(0.0, 0.04, 0.1) == 0.0
    assert backlash_follow(0.0, 0.3, 0.1) == pytest.approx(0.25)
    assert backlash_follow(0.25, 0.1, 0.1) == pytest.approx(0.15)


@pytest.mark.parametrize("lagged", [0.0, 0.02])
def test_a_steering_reversal_loses_the_backlash_width(lagged):
    b, rate, steps = 0.1, 1.0, 30  # 0.3 rad of actuator travel each way, period 0.01 s
    v = car(steering_backlash=b, steering_time_constant=lagged)
    if lagged:  # a lagged actuator is not a pure rate integrator: compare with the same car without play
        ref = car(steering_time_constant=lagged)
        drive(ref, DriveCommand(1.0, rate), steps)
        up = ref.state[3]
        drive(ref, DriveCommand(1.0, -rate), steps)
        down = up - ref.state[3]
    else:
        up = down = rate * steps * 0.01
    drive(v, DriveCommand(1.0, rate), steps)
    assert v.state[3] == pytest.approx(up - b / 2, abs=1e-9)  # the first half band, from the centre
    phi_top = v.state[3]
    drive(v, DriveCommand(1.0, -rate), steps)
    assert phi_top - v.state[3] == pytest.approx(down - b, abs=1e-9)  # the reversal loses b


def test_the_wheel_does_not_move_while_the_play_is_taken_up():
    v = car(steering_backlash=0.1)
    drive(v, DriveCommand(1.0, 1.0), 5)  # 0.05 rad = b/2 of actuator travel
    assert v.state[3] == pytest.approx(0.0, abs=1e-12)
    x, y, th, _ = v.state
    assert (x, y, th) == pytest.approx((0.05, 0.0, 0.0), abs=1e-12)  # straight on: phi stayed 0


# -- dead zones -----------------------------------------------------------------------------------
def test_dead_zone_operator():
    assert dead_zone(0.009, 0.01) == 0.0 and dead_zone(-0.009, 0.01) == 0.0
    assert dead_zone(0.02, 0.01) == 0.02 and dead_zone(-0.02, 0.01) == -0.02


def test_steering_dead_zone_ignores_small_rates_only():
    v = car(steering_dead_zone=0.05)
    drive(v, DriveCommand(0.0, 0.04), 100)
    assert v.state[3] == 0.0
    drive(v, DriveCommand(0.0, 0.06), 100)
    assert v.state[3] == pytest.approx(0.06, abs=1e-12)


def test_drive_dead_zone_ignores_small_speeds_only():
    v = car(drive_dead_zone=0.05)
    drive(v, DriveCommand(-0.04, 0.0), 100)
    assert v.state[0] == 0.0 and v.measure().drive_velocity == 0.0
    drive(v, DriveCommand(-0.06, 0.0), 100)
    assert v.state[0] == pytest.approx(-0.06, abs=1e-12)


# -- understeer -----------------------------------------------------------------------------------
def test_understeer_wheelbase_is_the_kinematic_one_at_rest_and_grows_with_v_squared():
    assert understeer_wheelbase(0.5, 3.0, 0.0) == 0.5
    assert understeer_wheelbase(0.5, 0.0, 0.1) == 0.5
    assert understeer_wheelbase(0.5, 2.0, 0.1) == pytest.approx(0.5 + 0.1 * 4 / GRAVITY)


@pytest.mark.parametrize("speed", [0.5, 2.0, -1.5])
def test_understeer_steady_state_radius(speed):
    """Steady-state turn of the linear bicycle model: R = (l + K_us v^2 / g) / tan(phi)."""
    wheelbase, k_us, phi = 0.4, 0.3, 0.35
    v = Vehicle(VehicleConfig(wheelbase=wheelbase, actuators=ActuatorOptions(understeer_gradient=k_us)), (0, 0, 0, phi))
    drive(v, DriveCommand(speed, 0.0), 200)
    x, y, _, _ = v.state
    radius = (wheelbase + k_us * speed ** 2 / GRAVITY) / math.tan(phi)
    assert math.hypot(x, y - radius) == pytest.approx(radius, abs=1e-9)
    assert radius > wheelbase / math.tan(phi)  # the understeering car turns wider than the kinematic one
    assert v.measure().yaw_rate == pytest.approx(speed / radius)


# -- sensing: bias, quantisation ------------------------------------------------------------------
def test_bias_offsets_each_measured_state():
    noise = NoiseOptions(x_bias=0.1, y_bias=-0.2, heading_bias=0.03, steering_bias=-0.04)
    m = Vehicle(VehicleConfig(noise=noise), (1.0, 2.0, 0.5, 0.2)).measure()
    assert (m.x, m.y, m.theta, m.phi) == pytest.approx((1.1, 1.8, 0.53, 0.16), abs=1e-12)


def test_bias_beside_noise_is_the_mean_of_the_readings():
    noise = NoiseOptions(position_std=0.01, x_bias=0.05, seed=3)
    v = Vehicle(VehicleConfig(noise=noise), (0, 0, 0, 0))
    xs = [v.measure().x for _ in range(4000)]
    assert statistics.fmean(xs) == pytest.approx(0.05, abs=4 * 0.01 / math.sqrt(4000))
    assert statistics.stdev(xs) == pytest.approx(0.01, rel=0.1)


def test_quantiser_error_is_within_half_a_step():
    q = 0.01
    for k in range(-500, 500):
        x = k * 0.0013 + 0.00017
        r = quantise(x, q)
        assert abs(r - x) <= q / 2 + 1e-15
        assert round(r / q) == pytest.approx(r / q, abs=1e-9)
    assert quantise(0.123, 0.0) == 0.123
    assert quantise(0.004, 0.01) == 0.0


def test_measurements_are_quantised_per_quantity():
    noise = NoiseOptions(position_resolution=0.01, heading_resolution=0.002, steering_resolution=0.005)
    m = Vehicle(VehicleConfig(noise=noise), (1.2345, -0.0071, 0.1234, 0.0512)).measure()
    assert (m.x, m.y, m.theta, m.phi) == pytest.approx((1.23, -0.01, 0.124, 0.05), abs=1e-12)


# -- profiles and validation ----------------------------------------------------------------------
def test_ideal_defaults_are_all_off_and_realistic_turns_the_new_options_on():
    a, n = ActuatorOptions(), NoiseOptions()
    assert a.steering_backlash == a.steering_dead_zone == a.drive_dead_zone == a.understeer_gradient == 0.0
    assert n.x_bias == n.y_bias == n.heading_bias == n.steering_bias == 0.0
    assert n.position_resolution == n.heading_resolution == n.steering_resolution == 0.0
    cfg = realistic(VehicleConfig())
    assert cfg.actuators == REALISTIC_ACTUATORS and cfg.noise == REALISTIC_NOISE
    assert all(getattr(REALISTIC_ACTUATORS, f) > 0 for f in
               ("steering_backlash", "steering_dead_zone", "drive_dead_zone", "understeer_gradient"))
    assert all(getattr(REALISTIC_NOISE, f) != 0 for f in
               ("x_bias", "y_bias", "heading_bias", "steering_bias", "position_resolution", "heading_resolution",
                "steering_resolution"))


@pytest.mark.parametrize("group,field,value", [
    ("actuators", "steering_backlash", -0.1), ("actuators", "understeer_gradient", math.nan),
    ("actuators", "drive_dead_zone", math.inf), ("noise", "heading_bias", math.nan),
    ("noise", "position_resolution", -1.0)])
def test_invalid_option_refused_naming_it(group, field, value):
    opts = ActuatorOptions(**{field: value}) if group == "actuators" else NoiseOptions(**{field: value})
    with pytest.raises(ValueError, match=field):
        Vehicle(VehicleConfig(**{group: opts}), (0, 0, 0, 0))


def test_every_realistic_run_stays_finite_under_a_wild_command_sequence():
    v = Vehicle(realistic(VehicleConfig(wheelbase=0.5)), (0, 0, 0, 0))
    for k in range(2000):
        v.step(DriveCommand(math.sin(k * 0.01) * 3, math.copysign(4.0, math.sin(k * 0.037))), 0.01)
        m = v.measure()
        assert all(math.isfinite(x) for x in (*v.state, m.x, m.y, m.theta, m.phi, m.yaw_rate))
        assert abs(v.state[3]) <= 0.6


# -- plumbing: scenario, simulator parameters, ROS arguments, headless -----------------------------
CIRCLE = {
    "name": "nonideal_circle",
    "vehicle": {"wheelbase": 1.0},
    "initial_state": [0.0, -0.5, 0.0, 0.0],
    "duration": 30.0,
    "control_period": 0.001,
    "reference": {"kind": "path", "curve": "circle", "params": {"radius": 3.0, "angular_velocity": 1 / 3}},
    "strategy": {"name": "input_scaling_path_following"},
}


def scenario(**changes):
    from car_tools.scenario import parse_scenario

    data = yaml.safe_load(yaml.safe_dump(CIRCLE))
    for key, value in changes.items():
        section, _, leaf = key.partition("__")
        if leaf:
            data.setdefault(section, {})[leaf] = value
        else:
            data[section] = value
    return parse_scenario(data)


def test_scenario_vehicle_keys_reach_the_vehicle_config():
    s = scenario(vehicle={"wheelbase": 1.0, "profile": "realistic",
                          "actuators": {"steering_backlash": 0.02, "understeer_gradient": 0.1},
                          "noise": {"y_bias": 0.03, "steering_resolution": 0.004}})
    a, n = s.vehicle.actuators, s.vehicle.noise
    assert (a.steering_backlash, a.understeer_gradient, n.y_bias, n.steering_resolution) == (0.02, 0.1, 0.03, 0.004)
    assert a.steering_dead_zone == REALISTIC_ACTUATORS.steering_dead_zone  # the rest from the profile
    with pytest.raises(ValueError, match="vehicle.actuators.steering_backlash"):
        scenario(vehicle={"actuators": {"steering_backlash": -0.1}})


def _parameters_from(args):
    from car_sim.nodes.simulator_params import PARAMETERS

    p = {s.name: s.default for s in PARAMETERS}
    for flag, item in zip(args[::2], args[1::2]):
        assert flag == "-p"
        name, _, text = item.partition(":=")
        p[name] = yaml.safe_load(text)
    return p


@pytest.mark.parametrize("profile", ["ideal", "realistic"])
def test_ros_simulator_arguments_rebuild_the_same_vehicle(profile):
    from car_sim.nodes.simulator_params import vehicle_config
    from car_tools.ros_run import simulator_args

    s = scenario(vehicle={"wheelbase": 0.6, "profile": profile, "noise": {"heading_bias": -0.01}})
    assert vehicle_config(_parameters_from(simulator_args(s, 3, "lockstep"))) == s.vehicle


def test_simulator_parameters_default_to_the_profile():
    from car_sim.nodes.simulator_params import PARAMETERS, vehicle_config

    p = {s.name: s.default for s in PARAMETERS}
    assert vehicle_config(p).actuators == ActuatorOptions() and vehicle_config(p).noise.x_bias == 0.0
    p["profile"] = "realistic"
    cfg = vehicle_config(p)
    assert cfg.actuators == REALISTIC_ACTUATORS
    assert cfg.noise == NoiseOptions(**{**REALISTIC_NOISE.__dict__, "seed": p["noise_seed"]})
    p.update(steering_backlash=0.0, x_bias=0.0)
    cfg = vehicle_config(p)
    assert cfg.actuators.steering_backlash == 0.0 and cfg.noise.x_bias == 0.0  # 0 = off, not the profile's


def test_controller_wheelbase_defaults_to_the_vehicle_and_reaches_both_runners(monkeypatch):
    import car_tools.headless as headless
    from car_tools.ros_run import controller_args, planner_args, simulator_args

    assert scenario().strategy.wheelbase is None
    s = scenario(strategy__wheelbase=0.9, duration=0.5, control_period=0.01)
    assert "wheelbase:=0.9" in controller_args(s, "lockstep") and "wheelbase:=0.9" in " ".join(planner_args(s))
    assert "wheelbase:=1.0" in simulator_args(s, 3, "lockstep")
    seen = []
    real = headless.make_strategy
    monkeypatch.setattr(headless, "make_strategy", lambda name, lc, gains: seen.append(lc) or real(name, lc, gains))
    headless.simulate(s)
    assert seen == [0.9]
    with pytest.raises(ValueError, match="strategy.wheelbase"):
        scenario(strategy__wheelbase=0.0)


def _distance_to_circle(arrays, last_s):
    t = arrays["t"]
    keep = t >= t[-1] - last_s
    d = abs(((arrays["x"][keep]) ** 2 + (arrays["y"][keep] - 3.0) ** 2) ** 0.5 - 3.0)
    return float((d ** 2).mean() ** 0.5)


def test_a_wrong_controller_wheelbase_changes_the_closed_loop_headless():
    """The path follower's law uses l in its steering input (the chained form's x4 = tan(phi) /
    (l cos^3)): a controller believing 0.8 m on a 1 m car drives another run from the same start,
    and with the true l it holds phi = atan(l / R) on the circle (the steady state of eq. 4)."""
    from car_tools.headless import simulate

    right, _, _, _ = simulate(scenario(duration=30.0, control_period=0.01))
    wrong, _, _, _ = simulate(scenario(duration=30.0, control_period=0.01, strategy__wheelbase=0.8))
    assert right["phi"][-1] == pytest.approx(math.atan(1.0 / 3.0), abs=2e-3)
    assert max(abs(a - b) for a, b in zip(wrong["phi"], right["phi"])) > 1e-2
    assert _distance_to_circle(right, 10.0) < 1e-3 < 0.01 < _distance_to_circle(wrong, 10.0)  # l error: an offset
    assert all(math.isfinite(float(v)) for v in wrong["phi"])


@pytest.mark.parametrize("period", [0.001, 0.1])
def test_control_periods_from_1_ms_to_100_ms_run_headless(period):
    from car_tools.headless import simulate

    s = scenario(control_period=period, duration=30.0)
    assert s.steps == round(30.0 / period)
    arrays, _, _, _ = simulate(s)
    assert len(arrays["t"]) == s.steps + 1 and arrays["t"][-1] == pytest.approx(30.0)
    assert all(math.isfinite(float(v)) for k in ("x", "y", "theta", "phi") for v in arrays[k])
    assert _distance_to_circle(arrays, 10.0) < 0.02  # still ends on the circle
