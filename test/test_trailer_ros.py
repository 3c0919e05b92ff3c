"""A car towing two trailers over ROS (simulator, planner, controller, recorder, visualizer, each a
process, lockstep) gives the trajectory.csv of its headless run byte for byte: the hitch angles go
over joint_states as hitch_1, hitch_2 and come back as theta_1, theta_2."""
import argparse

import pytest

from car_tools.headless import run_headless
from car_tools.ros_run import controller_args, run_ros, simulator_args, visualizer_args
from car_tools.scenario import parse_scenario

pytestmark = pytest.mark.ros

SCENARIO = {"name": "trailer2_ros_check", "description": "two trailers, static FL drives the car on a circle",
            "vehicle": {"model": "rear_drive", "wheelbase": 1.0, "trailers": [1.0, 0.8]},
            "initial_state": [0.0, -0.5, 0.0, 0.0, 0.1, -0.1], "duration": 3.0, "control_period": 0.01,
            "reference": {"kind": "trajectory", "curve": "circle", "params": {"radius": 3.0}},
            "strategy": {"name": "static_feedback_linearization"}}


def test_trailer_parameters_go_to_the_nodes_only_when_towing():
    s = parse_scenario(SCENARIO)
    sim = " ".join(simulator_args(s, 3, "lockstep"))
    assert "trailers:=[1.0, 0.8]" in sim and "initial_trailer_headings:=[0.1, -0.1]" in sim
    assert "initial_state:=[0.0, -0.5, 0.0, 0.0]" in sim
    assert "trailers:=[1.0, 0.8]" in " ".join(controller_args(s, "lockstep"))
    assert "trailers:=[1.0, 0.8]" in " ".join(visualizer_args(s))
    alone = parse_scenario({**SCENARIO, "vehicle": {"wheelbase": 1.0}, "initial_state": [0.0, -0.5, 0.0, 0.0]})
    for args in (simulator_args(alone, 3, "lockstep"), controller_args(alone, "lockstep"), visualizer_args(alone)):
        assert not any("trailer" in a for a in args)


@pytest.mark.slow  # about 10 s on the loaded 2-core machine
def test_ros_run_of_two_trailers_equals_headless_byte_for_byte(tmp_path, ros_domain_id):
    s = parse_scenario(SCENARIO)
    run_headless(s, tmp_path / "headless", figures=False)
    args = argparse.Namespace(mode="lockstep", domain_id=ros_domain_id, no_figures=True, quiet=True, timeout=600,
                              placement="auto", domain_check=0.0)
    metrics = run_ros(s, tmp_path / "ros", args)
    assert metrics["run"]["states_without_joint_states"] == metrics["run"]["states_without_command"] == 0
    ros = (tmp_path / "ros" / "trajectory.csv").read_bytes()
    assert ros.split(b"\n", 1)[0].startswith(b"t,x,y,theta,phi,v1,v2,theta_1,theta_2,")
    assert len(ros.splitlines()) == s.steps + 2
    assert ros == (tmp_path / "headless" / "trajectory.csv").read_bytes()
