"""Figures: the files exist, are real PNGs with content, and the drawing helpers are right."""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_tools import figures as F

PNG = b"\x89PNG\r\n\x1a\n"


def _arrays(n=5001):
    t = np.linspace(0.0, 10.0, n)
    return {"t": t, "x": t.copy(), "y": np.sin(t), "theta": np.arctan(np.cos(t)), "phi": 0.2 * np.sin(2 * t),
            "v1": 1.0 + 0.1 * np.cos(t), "v2": 0.4 * np.cos(2 * t)}


def _check_png(path):
    data = path.read_bytes()
    assert data[:8] == PNG
    assert len(data) > 15_000, f"{path.name} is only {len(data)} bytes"


def test_trajectory_figures(tmp_path):
    a = _arrays()
    ref = {k: v.copy() for k, v in a.items()}
    err = {k: 0.1 * np.exp(-a["t"]) for k in ("x", "y", "theta", "phi")}
    files = F.write_figures(tmp_path, a, "trajectory", 1.0, "demo", ref_states=ref, err=err)
    assert [p.name for p in files] == ["motion.png", "errors.png", "inputs.png"]
    for p in files:
        _check_png(p)


def test_goal_figures(tmp_path):
    a = _arrays()
    files = F.write_figures(tmp_path, a, "goal", 1.0, "demo", err={k: a[k] for k in ("x", "y", "theta", "phi")},
                            goal=(0.0, 0.0, 0.0))
    assert [p.name for p in files] == ["motion.png", "states.png", "inputs.png"]
    for p in files:
        _check_png(p)


def test_decimate_keeps_spikes_and_ends():
    n = 100_000
    v = np.zeros(n)
    v[12_345] = 7.0
    w = np.zeros(n)
    w[54_321] = -3.0
    idx = F.decimate(n, v, w, max_points=500)
    assert idx.size <= 600
    assert 12_345 in idx and 54_321 in idx and 0 in idx and n - 1 in idx
    assert np.all(np.diff(idx) > 0)
    assert F.decimate(10, v[:10]).tolist() == list(range(10))


def test_car_outline_geometry():
    wheelbase = 2.0
    parts = F.car_outline(1.0, 2.0, math.pi / 2, 0.3, wheelbase)
    front = parts["front"]
    centre = front.mean(axis=1)
    np.testing.assert_allclose(centre, [1.0, 2.0 + wheelbase], atol=1e-12)  # front axle l ahead along the heading
    d = front[:, 1] - front[:, 0]
    assert math.atan2(d[1], d[0]) == pytest.approx(math.pi / 2 + 0.3)  # steered by phi
    axle = parts["axle"]
    np.testing.assert_allclose(axle.mean(axis=1), [1.0, 2.0], atol=1e-12)  # rear axle at (x, y)
    assert parts["body"].shape == (2, 5)


def test_snapshots_are_equally_spaced_in_distance():
    t = np.linspace(0, 10, 10001)
    x = 1.0 - np.exp(-t)  # fast at first, then creeping to the goal
    idx = F.snapshot_indices(x, np.zeros_like(x), 5)
    assert idx[0] == 0 and idx[-1] == t.size - 1
    np.testing.assert_allclose(x[idx[1:-1]], np.array([0.25, 0.5, 0.75]) * x[-1], atol=1e-3)
    assert F.snapshot_indices(np.zeros(10), np.zeros(10), 3).tolist() == [0, 4, 9] or \
        F.snapshot_indices(np.zeros(10), np.zeros(10), 3).tolist() == [0, 5, 9]
