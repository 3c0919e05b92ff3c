"""A car towing trailers through the plumbing: the scenario schema, the simulated vehicle, the wire
(hitch_1..hitch_N on joint_states), the headless runner, trajectory.csv and the last-axle metrics."""
import math

import numpy as np
import pytest

from car_common.ros.codecs import ControlWire, JointStateFields, OdomPose, WorldWire, decode_joint_state
from car_common.trailer_geometry import axle_positions, trailer_headings_from_hitches
from car_common.types import DriveCommand
from car_sim.vehicle import (
    JACKKNIFE,
    REALISTIC_ACTUATORS,
    REALISTIC_NOISE,
    ActuatorOptions,
    Vehicle,
    VehicleConfig,
)
from car_tools.scenario import parse_scenario

TWO = {"name": "tr2", "description": "two trailers on a circle of radius 3 m",
       "vehicle": {"model": "rear_drive", "wheelbase": 1.0, "trailers": [1.0, 0.8]},
       "initial_state": [0.0, -0.5, 0.0, 0.0, 0.1, -0.1], "duration": 3.0, "control_period": 0.01,
       "reference": {"kind": "trajectory", "curve": "circle", "params": {"radius": 3.0}},
       "strategy": {"name": "static_feedback_linearization"}}


def scenario(**changes):
    data = {**TWO, "vehicle": dict(TWO["vehicle"])}
    for key, value in changes.items():
        if key.startswith("vehicle__"):
            data["vehicle"][key[len("vehicle__"):]] = value
        elif value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return parse_scenario(data)


# -- the scenario --------------------------------------------------------------------------------
def test_scenario_with_trailers_parses_and_four_values_align_the_trailers():
    s = scenario()
    assert s.trailers == (1.0, 0.8) and s.initial_state == (0.0, -0.5, 0.0, 0.0, 0.1, -0.1)
    aligned = scenario(initial_state=[1.0, 2.0, 0.5, 0.1])
    assert aligned.initial_state == (1.0, 2.0, 0.5, 0.1, 0.5, 0.5)
    assert parse_scenario({**TWO, "vehicle": {"wheelbase": 1.0}, "initial_state": [0, 0, 0, 0]}).trailers == ()


@pytest.mark.parametrize("trailers", [[0.0], [101.0], [1.0] * 6, [-1.0], ["a"]])
def test_bad_trailer_lengths_are_refused_naming_the_key_and_range(trailers):
    with pytest.raises(ValueError, match=r"vehicle\.trailers must be a list of 0 to 5 lengths, each in \(0, 100\] m"):
        scenario(vehicle__trailers=trailers)


def test_what_cannot_work_with_trailers_is_refused():
    with pytest.raises(ValueError, match="vehicle.trailers need vehicle.model rear_drive"):
        scenario(vehicle__model="front_drive")
    with pytest.raises(ValueError, match="initial_chained .* cannot place trailers"):
        scenario(initial_state=None, initial_chained=[0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"initial_state must be 4 values .* or 6 with the 2 trailer headings"):
        scenario(initial_state=[0.0, 0.0, 0.0, 0.0, 0.1])
    with pytest.raises(ValueError, match=r"initial_state must be 4 values \[x, y, theta, phi\] \(vehicle.trailers "
                                         r"has 0\)"):
        scenario(vehicle__trailers=[], initial_state=[0.0, 0.0, 0.0, 0.0, 0.1])


# -- the vehicle ---------------------------------------------------------------------------------
def _drive(vehicle, steps=300):
    for k in range(steps):
        vehicle.step(DriveCommand(1.0, 0.4 * math.cos(0.02 * k)), 0.01)
    return vehicle.state


@pytest.mark.parametrize("actuators", [ActuatorOptions(), ActuatorOptions(steering_time_constant=0.05),
                                       ActuatorOptions(steering_backlash=0.01), REALISTIC_ACTUATORS])
def test_trailers_do_not_change_the_car_and_follow_the_model(actuators):
    """The trailers are a cascade behind the car: its four states are those of the car alone under
    every actuator chain (to rounding: towing, the car is integrated in RK4 with the trailers, alone
    by car_sim.integrate, which takes the exact arc when the steering is still)."""
    alone = _drive(Vehicle(VehicleConfig(actuators=actuators), (0.0, 0.0, 0.2, 0.0)))
    towing = _drive(Vehicle(VehicleConfig(actuators=actuators, trailers=(1.0, 0.5)), (0.0, 0.0, 0.2, 0.0)))
    assert len(alone) == 4 and len(towing) == 6
    assert np.allclose(towing[:4], alone, atol=1e-10, rtol=0)
    assert towing[4] != 0.2 and towing[5] != towing[4]


def test_hitches_are_measured_exactly_and_their_rates_match_the_motion():
    config = VehicleConfig(trailers=(1.0,), noise=REALISTIC_NOISE)
    v = Vehicle(config, (0.0, 0.0, 0.0, 0.3, -0.2))
    v.step(DriveCommand(1.0, 0.1), 0.01)
    m = v.measure()
    assert m.hitches == (v.state[2] - v.state[4],) and m.theta != v.state[2]   # noise on theta only
    before = m.hitches[0]
    rate = m.hitch_rates[0]
    v.step(DriveCommand(1.0, 0.1), 1e-4)
    assert (v.hitch_angles()[0] - before) / 1e-4 == pytest.approx(rate, rel=1e-3)


def test_reversing_jackknifes_and_the_simulator_counts_it():
    v = Vehicle(VehicleConfig(trailers=(1.0,)), (0.0, 0.0, 0.0, 0.0, -0.3))
    for _ in range(400):
        v.step(DriveCommand(-1.0, 0.0), 0.01)
    assert abs(v.hitch_angles()[0]) >= math.pi / 2 and v.guards[JACKKNIFE] > 0
    forward = Vehicle(VehicleConfig(trailers=(1.0,)), (0.0, 0.0, 0.0, 0.0, -0.3))
    for _ in range(400):
        forward.step(DriveCommand(1.0, 0.0), 0.01)
    assert not forward.guards


def test_vehicle_refuses_a_wrong_start_and_wrong_trailers():
    with pytest.raises(ValueError, match="initial_state must be 4 or 6 finite numbers"):
        Vehicle(VehicleConfig(trailers=(1.0, 1.0)), (0.0, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"trailers must be 0 to 5 lengths, each in \(0, 100\] m"):
        Vehicle(VehicleConfig(trailers=(0.0,)), (0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="trailers need model rear_drive"):
        Vehicle(VehicleConfig(model="unicycle", trailers=(1.0,)), (0.0, 0.0, 0.0, 0.0))


# -- the wire --------------------------------------------------------------------------------------
def test_joint_states_carry_the_hitches_and_the_controller_decodes_the_full_state():
    v = Vehicle(VehicleConfig(trailers=(1.0, 0.8)), (0.5, 0.2, 0.3, 0.1, 0.2, -0.4))
    v.step(DriveCommand(1.0, 0.2), 0.01)
    m = v.measure()
    fields = decode_joint_state(WorldWire(trailers=2).encode_joint_states(10_000_000, m))
    assert fields.name == ["steering", "rear_wheel", "hitch_1", "hitch_2"]
    assert tuple(fields.position[2:]) == m.hitches and tuple(fields.velocity[2:]) == m.hitch_rates
    odom = OdomPose(10_000_000, m.x, m.y, 0.0, 0.0, math.sin(m.theta / 2), math.cos(m.theta / 2))
    state, reason = ControlWire(2).state(odom, fields)
    assert reason == "" and len(state) == 6
    assert state[4:] == trailer_headings_from_hitches(state[2], m.hitches)
    assert state[4:] == pytest.approx(v.state[4:], abs=1e-12)
    # exactly the state the headless runner hands the controller (car_tools.headless.simulate)
    from car_common.frames import through_quaternion
    from car_common.ros.codecs import decode_odom
    wire_odom = decode_odom(WorldWire(trailers=2).encode_odom(10_000_000, m))
    theta = through_quaternion(m.theta)
    assert ControlWire(2).state(wire_odom, fields) == ((m.x, m.y, theta, m.phi,
                                                        *trailer_headings_from_hitches(theta, m.hitches)), "")
    bare = JointStateFields(10_000_000, ["steering", "rear_wheel"], [0.1, 0.0], [0.0, 0.0])
    assert ControlWire(2).hitch_problem(bare)[0] == "joint_states_without_hitches"
    assert ControlWire(0).hitch_problem(bare) == ("", "")
    assert ControlWire(2).hitch_problem(fields) == ("", "")
    nan = JointStateFields(10_000_000, fields.name, [*fields.position[:3], math.nan], list(fields.velocity))
    assert ControlWire(2).hitch_problem(nan) == ("non_finite_hitch", "non-finite hitch_2")
    # the car tows more trailers than the controller knows: a trailer law would steer the wrong axle
    assert ControlWire(1).hitch_problem(fields)[0] == "extra_hitch_joints"
    assert ControlWire(2).state(odom, bare) == (None, "joint_states has no 'hitch_1' position (2 trailers configured)")
    assert len(ControlWire(0).state(odom, fields)[0]) == 4


def test_the_car_alone_publishes_the_joint_states_it_always_did():
    m = Vehicle(VehicleConfig(), (0.0, 0.0, 0.0, 0.1)).measure()
    fields = decode_joint_state(WorldWire().encode_joint_states(0, m))
    assert fields.name == ["steering", "rear_wheel"] and len(fields.position) == 2


# -- headless runs and their outputs -------------------------------------------------------------
def test_headless_run_writes_trailer_headings_and_hitch_metrics(tmp_path):
    from car_tools.headless import run_headless
    from car_tools.report import read_trajectory_csv

    s = scenario(duration=20.0, initial_state=[0.0, -3.0, 0.0, 0.0])   # on the circle of radius 3
    result = run_headless(s, tmp_path, figures=False)
    header = (tmp_path / "trajectory.csv").read_text().split("\n", 1)[0].split(",")
    assert header[:9] == ["t", "x", "y", "theta", "phi", "v1", "v2", "theta_1", "theta_2"]
    arrays = read_trajectory_csv(tmp_path / "trajectory.csv")
    beta1 = arrays["theta"][-1] - arrays["theta_1"][-1]
    beta2 = arrays["theta_1"][-1] - arrays["theta_2"][-1]
    # settled on the circle: sin(beta_1) = d_1 / R, sin(beta_2) = d_2 / sqrt(R^2 - d_1^2)
    assert math.sin(beta1) == pytest.approx(1.0 / 3.0, abs=1e-3)
    assert math.sin(beta2) == pytest.approx(0.8 / math.sqrt(9.0 - 1.0), abs=1e-3)
    trailers = result.metrics["trailers"]
    assert trailers["lengths"] == [1.0, 0.8] and not trailers["jackknifed"]
    assert trailers["max_abs_hitch"][0]["value"] >= abs(beta1)


def test_car_alone_run_has_no_trailer_columns(tmp_path):
    from car_tools.headless import run_headless

    s = scenario(vehicle__trailers=[], initial_state=[0.0, -0.5, 0.0, 0.0])
    run_headless(s, tmp_path, figures=False)
    header = (tmp_path / "trajectory.csv").read_text().split("\n", 1)[0]
    assert "theta_1" not in header
    import json
    assert "trailers" not in json.loads((tmp_path / "metrics.json").read_text())


def test_batch_routes_trailer_runs_to_the_scalar_loop():
    from car_tools.batch_run import batch_reason

    assert batch_reason(scenario()).startswith("vehicle: tows 2 trailer(s)")


def test_last_trailer_axle_is_where_the_errors_are_taken(monkeypatch):
    """A strategy steering the last axle (steered_point last_trailer_axle) is measured there: a run
    whose last axle sits on the goal has zero goal error though the car is 1.8 m away."""
    import car_tools.steered_point as sp
    from car_tools.report import analyse
    from car_tools.steered_point import at_last_axle

    s = parse_scenario({**TWO, "reference": {"kind": "goal", "goal": [0.0, 0.0, 0.0]},
                        "strategy": {"name": "nonsmooth_time_varying"}, "initial_state": [1.8, 0.0, 0.0, 0.0]})
    t = np.linspace(0.0, 1.0, 11)
    arrays = {"t": t, "x": np.full(11, 1.8), "y": np.zeros(11), "theta": np.zeros(11), "phi": np.zeros(11),
              "v1": np.zeros(11), "v2": np.zeros(11), "theta_1": np.zeros(11), "theta_2": np.zeros(11)}
    shifted = at_last_axle(arrays, (1.0, 0.8))
    assert (shifted["x"][0], shifted["y"][0]) == pytest.approx(axle_positions(1.8, 0.0, (0.0, 0.0), (1.0, 0.8))[-1])
    car_metrics, _ = analyse(arrays, s, s.reference.goal)
    assert car_metrics["final_error"]["cartesian"] == pytest.approx(1.8)
    monkeypatch.setattr(sp, "steered_point_of", lambda name: sp.LAST_TRAILER_AXLE)
    metrics, plot = analyse(arrays, s, s.reference.goal)
    assert metrics["steered_point"] == "last_trailer_axle"
    assert metrics["final_error"]["cartesian"] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="no column theta_2"):
        at_last_axle({k: v for k, v in arrays.items() if k != "theta_2"}, (1.0, 0.8))


FAKE_LAW = '''
from car_control.reference.kinds import ReferenceKind
from car_control.strategies.base import Strategy, StrategyOutput

SEEN = []


class FakeTrailerLaw(Strategy):
    """Drives straight at 1 m/s and keeps the states it was given."""
    name = "test_trailer_law"
    _reference_kind = ReferenceKind.GOAL
    steered_point = "last_trailer_axle"
    uses_trailers = True

    def command(self, t, state, reference):
        SEEN.append(tuple(state))
        return StrategyOutput(1.0, 0.0)


STRATEGY = FakeTrailerLaw
'''


def test_a_trailer_law_gets_the_full_state_and_is_measured_at_the_last_axle(tmp_path, monkeypatch):
    import importlib
    import json
    import sys

    from car_control import strategies
    from car_tools.headless import run_headless
    from car_tools.report import read_trajectory_csv

    (tmp_path / "fake_trailer_law_module.py").write_text(FAKE_LAW)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(strategies._MODULES, "test_trailer_law", "fake_trailer_law_module")
    data = {**TWO, "initial_state": [0.0, 0.0, 0.0, 0.0, 0.3, 0.1], "duration": 1.0,
            "reference": {"kind": "goal", "goal": [1.0, 0.0, 0.0]}, "strategy": {"name": "test_trailer_law"}}
    with pytest.raises(ValueError, match="controls a car towing trailers: give vehicle.trailers"):
        parse_scenario({**data, "vehicle": {"wheelbase": 1.0}, "initial_state": [0.0, 0.0, 0.0, 0.0]})
    s = parse_scenario(data)
    run_headless(s, tmp_path / "out", figures=False)
    seen = importlib.import_module("fake_trailer_law_module").SEEN
    assert len(seen) == s.steps + 1 and all(len(q) == 6 for q in seen)
    assert seen[0] == (0.0, 0.0, 0.0, 0.0, 0.3, 0.1)
    arrays = read_trajectory_csv(tmp_path / "out" / "trajectory.csv")
    assert np.array_equal(arrays["theta_1"], [q[4] for q in seen])
    x_n, y_n = axle_positions(arrays["x"][-1], arrays["y"][-1], (arrays["theta_1"][-1], arrays["theta_2"][-1]),
                              (1.0, 0.8))[-1]
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["steered_point"] == "last_trailer_axle"
    assert metrics["final_error"]["x"] == pytest.approx(x_n - 1.0, abs=1e-12)   # goal frame: last axle - goal
    assert metrics["final_error"]["y"] == pytest.approx(y_n, abs=1e-12)
    assert arrays["x_g"][-1] == pytest.approx(x_n - 1.0, abs=1e-12)
    sys.modules.pop("fake_trailer_law_module", None)


def test_a_reversing_run_jackknifes_and_says_so():
    """Backing straight up with a bent hitch: beta grows like tan(beta/2) ~ exp(|v1| t / d) until the
    trailers fold (|beta| >= pi/2): the run's guards count it and the metrics say jackknifed."""
    from car_tools.headless import run_headless

    s = parse_scenario({**TWO, "duration": 6.0, "initial_state": [0.0, 0.0, math.pi, 0.0, math.pi + 0.3, math.pi],
                        "reference": {"kind": "trajectory", "curve": "line", "direction": "backward"}})
    result = run_headless(s, None, figures=False)
    assert result.metrics["trailers"]["jackknifed"]
    assert result.metrics["trailers"]["max_abs_hitch"][0]["value"] >= math.pi / 2
    assert result.guards["vehicle_jackknife"]["count"] > 0


def test_hitch_joint_states_are_rclpys_own_bytes():
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    v = Vehicle(VehicleConfig(trailers=(1.0, 0.8, 0.6)), (0.0, 0.0, 0.3, 0.1, 0.2, -0.4, 0.0))
    v.step(DriveCommand(1.0, 0.2), 0.01)
    m = v.measure()
    msg = JointState(name=["steering", "rear_wheel", "hitch_1", "hitch_2", "hitch_3"],
                     position=[m.phi, m.rear_wheel_angle, *m.hitches],
                     velocity=[m.steering_rate, m.drive_velocity / 0.3, *m.hitch_rates])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1, 500
    assert WorldWire(wheel_rate_per_speed=1 / 0.3, trailers=3).encode_joint_states(1_000_000_500, m) \
        == serialize_message(msg)
