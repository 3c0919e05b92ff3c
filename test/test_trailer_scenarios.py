"""The shipped scenarios of a car towing trailers (issue 14's done-when): headless, the last trailer
ends within 1 cm of its reference (tracking) or within 5 cm and 0.05 rad of the goal (parking), no
hitch angle reaches pi/2 (nor the laws' hitch limit); over ROS (every node a process, lockstep)
the run's trajectory.csv equals the headless one byte for byte."""
from __future__ import annotations

import argparse
import math

import pytest

from car_tools.headless import run_headless
from car_tools.ros_run import run_ros
from car_tools.scenario import load_scenario

TRACKING = ("trailer1_track_eight", "trailer2_track_circle")
PARKING = ("trailer1_park",)
PATH = ("trailer1_path_circle",)


@pytest.fixture(scope="module")
def headless_runs(tmp_path_factory):
    """Each scenario's headless run, once: (scenario, metrics, output folder)."""
    out = {}
    for name in TRACKING + PARKING + PATH:
        scenario = load_scenario(name)
        folder = tmp_path_factory.mktemp(name)
        out[name] = (scenario, run_headless(scenario, folder, figures=False).metrics, folder)
    return out


def _hitch_peaks(metrics: dict) -> list[float]:
    return [h["value"] for h in metrics["trailers"]["max_abs_hitch"]]


@pytest.mark.parametrize("name", TRACKING)
def test_the_last_trailer_tracks_its_reference_within_1_cm(name, headless_runs):
    scenario, metrics, _ = headless_runs[name]
    assert scenario.strategy.name == "trailer_dynamic_feedback_linearization"
    assert metrics["steered_point"] == "last_trailer_axle"
    assert metrics["final_error"]["cartesian"] < 0.01, metrics["final_error"]
    assert metrics["time_to_converge"] is not None and metrics["time_to_converge"] < scenario.duration / 2
    limit = scenario.strategy.gains.get("hitch_limit", 1.2)
    assert max(_hitch_peaks(metrics)) < min(limit, math.pi / 2)
    assert not metrics["trailers"]["jackknifed"]


@pytest.mark.parametrize("name", PARKING)
def test_the_last_trailer_parks_within_5_cm_and_0_05_rad(name, headless_runs):
    scenario, metrics, _ = headless_runs[name]
    assert metrics["steered_point"] == "last_trailer_axle"
    final = metrics["final_error"]
    assert final["cartesian"] < 0.05 and abs(final["theta"]) < 0.05, final
    assert max(_hitch_peaks(metrics)) < math.pi / 2
    assert not metrics["trailers"]["jackknifed"]


@pytest.mark.parametrize("name", PATH)
def test_the_last_trailer_follows_its_path_within_1_mm(name, headless_runs):
    scenario, metrics, _ = headless_runs[name]
    assert scenario.strategy.name == "trailer_input_scaling_path_following"
    assert metrics["steered_point"] == "last_trailer_axle"
    assert abs(metrics["final_distance"]) < 1e-3, metrics["final_distance"]
    assert max(_hitch_peaks(metrics)) < math.pi / 2
    assert not metrics["trailers"]["jackknifed"]


@pytest.mark.ros
@pytest.mark.slow  # four ROS runs of 30-60 sim s at 100 Hz: about a minute and a half on a loaded machine
@pytest.mark.parametrize("name", TRACKING + PARKING + PATH)
def test_ros_run_equals_the_headless_run_byte_for_byte(name, headless_runs, tmp_path, ros_domain_id):
    scenario, _, folder = headless_runs[name]
    args = argparse.Namespace(mode="lockstep", domain_id=ros_domain_id, no_figures=True, quiet=True, timeout=900,
                              placement="auto", domain_check=0.0)
    metrics = run_ros(scenario, tmp_path / "ros", args)
    assert metrics["run"]["states_without_joint_states"] == metrics["run"]["states_without_command"] == 0
    ros = (tmp_path / "ros" / "trajectory.csv").read_bytes()
    assert len(ros.splitlines()) == scenario.steps + 2
    assert ros == (folder / "trajectory.csv").read_bytes()
