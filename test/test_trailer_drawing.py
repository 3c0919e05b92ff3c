"""The trailers as drawn: markers (car_common.markers.trailer_shapes), the motion figure and the
animation's outlines (car_tools.trailer_figures) at the axle positions of the model's geometry."""
import math

import numpy as np
import pytest

from car_common.markers import CUBE, LINE_STRIP, TRAILER_SHAPES, CarGeometry, trailer_shapes
from car_common.trailer_geometry import axle_positions
from car_tools.trailer_figures import last_axle_xy, trailer_outlines


def test_marker_shapes_sit_on_the_axles_and_the_drawbar_reaches_the_hitch():
    headings, lengths = (0.3, -0.2), (1.0, 0.8)
    points = axle_positions(1.0, 2.0, headings, lengths)
    shapes = trailer_shapes(1.0, 2.0, headings, lengths, CarGeometry.of_wheelbase(1.0))
    assert len(shapes) == 2 * TRAILER_SHAPES and len({(s.ns, s.id) for s in shapes}) == len(shapes)
    for i, (heading, length) in enumerate(zip(headings, lengths)):
        body, axle, left, right, bar = shapes[TRAILER_SHAPES * i:TRAILER_SHAPES * (i + 1)]
        ax, ay = points[i + 1]
        assert body.kind == CUBE and body.yaw == heading and body.scale[0] == pytest.approx(0.8 * length)
        assert (body.x, body.y) == pytest.approx((ax + 0.2 * length * math.cos(heading),
                                                  ay + 0.2 * length * math.sin(heading)))
        assert (axle.x, axle.y) == pytest.approx((ax, ay))
        assert math.hypot(left.x - right.x, left.y - right.y) == pytest.approx(0.5)   # the car's width
        assert bar.kind == LINE_STRIP and bar.points[-1][:2] == pytest.approx(points[i])
    assert trailer_shapes(0.0, 0.0, (), (), CarGeometry.of_wheelbase(1.0)) == []


def test_figure_outlines_and_the_last_axle_path():
    parts = trailer_outlines(0.0, 0.0, (0.0,), (2.0,), 1.0)
    assert len(parts) == 1
    body = parts[0]["body"]
    assert body[0].min() == pytest.approx(-2.0 - 0.4) and body[0].max() == pytest.approx(-2.0 + 1.2)
    assert parts[0]["drawbar"][:, -1] == pytest.approx([0.0, 0.0])
    arrays = {"t": np.arange(3.0), "x": np.array([0.0, 1.0, 2.0]), "y": np.zeros(3), "theta": np.zeros(3),
              "theta_1": np.full(3, math.pi / 2)}
    lx, ly = last_axle_xy(arrays, (1.5,))
    assert lx == pytest.approx([0.0, 1.0, 2.0]) and ly == pytest.approx([-1.5] * 3)


def test_motion_figure_and_animation_of_a_towing_run(tmp_path):
    from car_tools.animation import Scene, scene_inputs, write_animation
    from car_tools.headless import run_headless
    from car_tools.report import read_trajectory_csv
    from car_tools.scenario import parse_scenario

    s = parse_scenario({"name": "tr1", "vehicle": {"wheelbase": 1.0, "trailers": [1.0]},
                        "initial_state": [0.0, -0.5, 0.0, 0.0], "duration": 2.0, "control_period": 0.01,
                        "reference": {"kind": "trajectory", "curve": "circle", "params": {"radius": 3.0}},
                        "strategy": {"name": "static_feedback_linearization"}})
    result = run_headless(s, tmp_path, figures=True)
    assert "motion.png" in result.metrics["files"] and (tmp_path / "motion.png").stat().st_size > 0
    arrays = read_trajectory_csv(tmp_path / "trajectory.csv")
    written = write_animation(tmp_path / "a.gif", arrays, s, fmt="gif", stride=50, progress=False)
    assert (tmp_path / "a.gif").stat().st_size > 0 and written["frames"] >= 2
    idx = np.array([0, 150])
    scene = Scene(arrays, scene_inputs(arrays, s, idx), "t", idx, 1.0)
    scene.frame(1)
    want = trailer_outlines(float(arrays["x"][150]), float(arrays["y"][150]), [float(arrays["theta_1"][150])],
                            (1.0,), 1.0)[0]
    for name, line in scene.trailer_parts[0].items():
        assert np.allclose(line.get_xdata(), want[name][0]) and np.allclose(line.get_ydata(), want[name][1])
