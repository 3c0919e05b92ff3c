"""The trailers in the figures and the animation (pure matplotlib data: polylines, no pyplot state).

A car towing N on-axle trailers (``vehicle.trailers``, the run's columns ``theta_1..theta_N``) is
drawn with, for trailer i, a body rectangle from 0.2 d_i behind its axle to 0.6 d_i ahead of it
(as wide as the car: 0.5 l), its axle with two wheels and the drawbar from the body to the hitch,
the previous axle's midpoint (:func:`car_common.trailer_geometry.axle_positions`); the motion
figure adds the path of the last trailer's axle midpoint.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from car_common.trailer_geometry import axle_positions


def trailer_outlines(x: float, y: float, headings: Sequence[float], lengths: Sequence[float], wheelbase: float
                     ) -> list[dict[str, np.ndarray]]:
    """Per trailer, polylines (2 x k arrays) ``body``, ``axle``, ``left``, ``right`` (wheels) and
    ``drawbar`` of the trailers behind the car at rear axle ``(x, y)``."""
    width, wheel = 0.5 * wheelbase, 0.25 * wheelbase
    points = axle_positions(x, y, headings, lengths)
    out = []
    for i, (heading, length) in enumerate(zip(headings, lengths)):
        ax, ay = points[i + 1]
        c, s = math.cos(heading), math.sin(heading)

        def world(px, py, ax=ax, ay=ay, c=c, s=s) -> np.ndarray:
            px, py = np.asarray(px, dtype=float), np.asarray(py, dtype=float)
            return np.vstack((ax + c * px - s * py, ay + s * px + c * py))

        front = 0.6 * length
        out.append({
            "body": world([-0.2 * length, front, front, -0.2 * length, -0.2 * length],
                          [-width / 2, -width / 2, width / 2, width / 2, -width / 2]),
            "axle": world([0.0, 0.0], [-width / 2, width / 2]),
            "left": world([-wheel / 2, wheel / 2], [width / 2, width / 2]),
            "right": world([-wheel / 2, wheel / 2], [-width / 2, -width / 2]),
            "drawbar": np.hstack((world([front], [0.0]), np.array(points[i], dtype=float).reshape(2, 1))),
        })
    return out


def trailer_headings_of(arrays: Mapping[str, np.ndarray], n: int) -> np.ndarray:
    """The columns ``theta_1..theta_n`` as an (rows x n) array."""
    return np.column_stack([np.asarray(arrays[f"theta_{i}"], dtype=float) for i in range(1, n + 1)])


def last_axle_xy(arrays: Mapping[str, np.ndarray], lengths: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """The path of the last trailer's axle midpoint (m), every row."""
    from car_tools.steered_point import at_last_axle

    shifted = at_last_axle(arrays, lengths)
    return shifted["x"], shifted["y"]


def draw_trailers(ax: Any, arrays: Mapping[str, np.ndarray], lengths: Sequence[float], picks: Sequence[int],
                  wheelbase: float, shades: Sequence[float]) -> None:
    """Onto ``ax``: the trailers at the rows ``picks`` (grey ``shades``, as the car outlines) and
    the last axle's path."""
    from matplotlib.collections import LineCollection

    n = len(lengths)
    if n == 0:
        return
    headings = trailer_headings_of(arrays, n)
    lines, colors, wheels, bars = [], [], [], []
    for i, shade in zip(picks, shades):
        for part in trailer_outlines(float(arrays["x"][i]), float(arrays["y"][i]), headings[i], lengths, wheelbase):
            lines.extend((part["body"].T, part["axle"].T))
            colors.extend([(0.45 + 0.4 * shade, 0.35 + 0.3 * shade, 0.75)] * 2)
            wheels.extend((part["left"].T, part["right"].T))
            bars.append(part["drawbar"].T)
    ax.add_collection(LineCollection(lines, colors=colors, linewidths=0.9))
    ax.add_collection(LineCollection(wheels, colors="k", linewidths=2.2, capstyle="butt"))
    ax.add_collection(LineCollection(bars, colors="0.2", linewidths=0.8))
    lx, ly = last_axle_xy(arrays, lengths)
    ax.plot(lx, ly, color="C4", lw=1.2, label=f"trailer {n} axle midpoint")
