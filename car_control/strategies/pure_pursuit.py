"""Pure pursuit path tracking on the rear axle (Coulter 1992; seed notes, "Path-tracking baselines").

The carrot is the point of the path a look-ahead arc length ``L_f`` ahead of the rear axle's
projection (behind it when driving backwards), with the speed-scaled look-ahead (Coulter 1992;
PythonRobotics' defaults k = 0.1 s, L_0 = 2 m)::

    L_f = k |v| + L_0                                      (m)

In the body frame of the rear axle the carrot is (x_b, y_b) at distance D = hypot(x_b, y_b). The
arc through the rear axle, tangent to the heading and through the carrot, has the curvature of
Nav2's Regulated Pure Pursuit, equal to Coulter's 2 sin(alpha)/D with alpha the carrot's bearing::

    kappa = 2 y_b / (x_b^2 + y_b^2),     delta = atan(l kappa)     (eq. (4): theta' = tan(phi)/l v1)

Why this form and not delta = atan(2 l sin(alpha) / L_f): a car on a circle of radius r concentric
with a path circle of radius R, carrot on the path at distance D from the car, has the carrot's
lateral coordinate y_b = (D^2 + r^2 - R^2) / (2 r), so kappa = 2 y_b / D^2 = 1/r only when r = R:
the circle is the only steady state, with no offset, whatever D is. With the look-ahead L_f in the
denominator instead of the true carrot distance D (the carrot picked by arc length, D = 2 R sin(L_f /
(2 R)) < L_f on the circle), the commanded curvature on the path is 2 sin(L_f/(2R)) / L_f < 1/R and
the car settles on a concentric circle OUTSIDE the path: solving 2 sin(alpha(r)) / L_f = 1/r for
the car radius r gives r - R = 1.3 cm for L_f = 2.1 m, R = 3 m (0.7 mm for L_f = 1 m). With the
true distance D there is no offset: in steady state on the path circle delta = atan(l / R).

Drive velocity: the gain ``path_speed`` (m/s). Driving backwards (``path_speed`` < 0, or a
segment after a cusp of a :class:`~car_control.reference.path.PathSequence`, where the car heads
against the path tangent) the carrot lies behind the car and the same curvature steers the rear
axle, which then leads: tan(phi) = l kappa turns it along the arc backwards too.

Optional curvature-regulated speed (Nav2 Regulated Pure Pursuit, ``regulate_speed``): when the
commanded turning radius 1/|kappa| is below ``regulated_min_radius`` (0.9 m) the speed is scaled by
(1/|kappa|) / regulated_min_radius, but not below ``regulated_min_speed`` (0.25 m/s). Off by
default.

The steering angle goes to the car through the servo of :mod:`car_control.strategies._steering`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from car_common.frames import wrap_angle
from car_control.reference.batch_path import BatchPathTracker
from car_control.reference.kinds import ReferenceKind
from car_control.reference.path import PathSequence
from car_control.reference.path_coordinates import PathTracker
from car_control.strategies import _batch_steering
from car_control.strategies._steering import SERVO_GAIN, SERVO_GAIN_DOC, curvature_to_steering, steering_rate_to
from car_control.strategies.base import State, Strategy, StrategyOutput, gain

#: Below this carrot distance (m) the carrot is too close to give a curvature: steer straight.
_MIN_CARROT_DISTANCE = 1e-6


@dataclass(frozen=True)
class PurePursuitGains:
    path_speed: float = gain(1.0, "desired speed along the path, m/s (negative: backwards, carrot behind)")
    lookahead_gain: float = gain(0.1, "k in L_f = k |v| + L_0, s (PythonRobotics)", minimum=0.0)
    lookahead_min: float = gain(2.0, "L_0 in L_f = k |v| + L_0, m (PythonRobotics)", minimum=0.0,
                                exclusive_minimum=True)
    max_steering_angle: float = gain(1.2, "steering angle the law asks for at most, rad", minimum=0.0,
                                     maximum=1.5, exclusive_minimum=True)
    servo_gain: float = gain(SERVO_GAIN, SERVO_GAIN_DOC, minimum=0.0, exclusive_minimum=True)
    regulate_speed: int = gain(0, "1: Nav2 curvature-regulated speed on, 0: off", minimum=0, maximum=1,
                               integer=True)
    regulated_min_radius: float = gain(0.9, "turning radius below which the speed is scaled down, m (Nav2)",
                                       minimum=0.0, exclusive_minimum=True)
    regulated_min_speed: float = gain(0.25, "smallest regulated speed, m/s (Nav2)", minimum=0.0)


def regulated_speed(speed: float, curvature: float, min_radius: float, min_speed: float) -> float:
    """Nav2's curvature heuristic: ``speed`` (m/s) scaled by radius / min_radius when the turning
    radius 1/|curvature| (m) is below ``min_radius``, never below ``min_speed`` in magnitude."""
    radius = 1.0 / abs(curvature) if curvature != 0.0 else math.inf
    if radius >= min_radius:
        return speed
    scaled = abs(speed) * radius / min_radius
    return math.copysign(min(abs(speed), max(scaled, min_speed)), speed)


def batch_regulated_speed(speed: np.ndarray, curvature: np.ndarray, min_radius: float, min_speed: float
                          ) -> np.ndarray:
    """:func:`regulated_speed` elementwise (same operations): ``speed`` [N] (m/s) scaled down where
    the turning radius 1/|curvature| (m) is below ``min_radius``."""
    with np.errstate(divide="ignore"):
        radius = np.where(curvature != 0.0, 1.0 / np.abs(curvature), math.inf)
    size = np.abs(speed)
    scaled = size * radius / min_radius
    regulated = np.copysign(np.minimum(size, np.maximum(scaled, min_speed)), speed)
    return np.where(radius >= min_radius, speed, regulated)


def carrot_curvature(x_b: float, y_b: float) -> float:
    """Curvature (1/m) of the arc through the origin, tangent to the x axis, through (x_b, y_b)
    (body frame, m): 2 y_b / (x_b^2 + y_b^2) (Coulter 1992; Nav2). 0 for a carrot at the origin."""
    d2 = x_b * x_b + y_b * y_b
    if d2 < _MIN_CARROT_DISTANCE ** 2:
        return 0.0
    return 2.0 * y_b / d2


class PurePursuit(Strategy):
    """Pure pursuit: steer the rear axle on the arc through the carrot a look-ahead ahead."""

    name = "pure_pursuit"
    Gains = PurePursuitGains
    _reference_kind = ReferenceKind.PATH
    steered_point: ClassVar[str] = "rear_axle"

    def reset(self) -> None:
        self._tracker = PathTracker()

    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        g = self.gains
        x, y, theta, phi = state
        u = g.path_speed
        along = 1.0 if u >= 0 else -1.0          # travel along the path: +s or -s
        pc = self._tracker.coordinates(state, reference, along)
        segment = reference.segments[self._tracker.segment] if isinstance(reference, PathSequence) else reference
        forward = 1.0 if math.cos(pc.theta_p) >= 0 else -1.0  # car heads along the tangent: drives forward
        lookahead = g.lookahead_gain * abs(u) + g.lookahead_min
        cx, cy, *_ = segment.evaluate(pc.s + along * lookahead)
        ct, st = math.cos(theta), math.sin(theta)
        x_b = (cx - x) * ct + (cy - y) * st
        y_b = -(cx - x) * st + (cy - y) * ct
        kappa = carrot_curvature(x_b, y_b)
        delta = curvature_to_steering(kappa, self.wheelbase)
        v1 = along * forward * abs(u)
        if g.regulate_speed:
            v1 = regulated_speed(v1, kappa, g.regulated_min_radius, g.regulated_min_speed)
        v2 = steering_rate_to(delta, phi, g.servo_gain, g.max_steering_angle)
        diagnostics: dict[str, float | str] = {
            "s": pc.s, "d": pc.d, "theta_p": wrap_angle(pc.theta_p), "curvature": pc.c,
            "lookahead": lookahead, "carrot_x": cx, "carrot_y": cy, "carrot_distance": math.hypot(x_b, y_b),
            "alpha": math.atan2(y_b, x_b), "pursuit_curvature": kappa, "delta": delta,
            "segment": float(self._tracker.segment), "error_norm": abs(pc.d),
        }
        return StrategyOutput(v1, v2, diagnostics)

    def batch_command(self, t: float, states: np.ndarray, references: Any) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`command` for N runs at once (numpy, same formulas and operation order; no diagnostics).

        ``states`` is ``[N, 4]``, ``references`` one :class:`SampledPath` per run (a PathSequence:
        TypeError, the runner then uses :meth:`command`). Each run keeps its projection hint as the
        scalar :class:`PathTracker` does (:meth:`batch_reset` forgets it); the carrot is the run's
        path evaluated ``L_f = k |v| + L_0`` ahead of the projection, the curvature
        ``2 y_b / (x_b^2 + y_b^2)`` to it and ``delta = atan(l kappa)`` (eq. (4)).
        """
        g = self.gains
        u = g.path_speed
        along = 1.0 if u >= 0 else -1.0
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is None:
            tracker = self._batch_tracker = BatchPathTracker()
        s, _d, theta_p, phi, _c, _dc, _ddc = tracker.coordinates(states, references)
        forward = np.where(np.cos(theta_p) >= 0, 1.0, -1.0)
        lookahead = g.lookahead_gain * abs(u) + g.lookahead_min
        cx, cy = tracker.evaluate(s + along * lookahead, 2)
        x, y, theta = states[:, 0], states[:, 1], states[:, 2]
        ct, st = np.cos(theta), np.sin(theta)
        dx, dy = cx - x, cy - y
        x_b = dx * ct + dy * st
        y_b = -dx * st + dy * ct
        d2 = x_b * x_b + y_b * y_b
        near = d2 < _MIN_CARROT_DISTANCE ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = np.where(near, 0.0, 2.0 * y_b / d2)
        delta = _batch_steering.curvature_to_steering(kappa, self.wheelbase)
        v1 = along * forward * abs(u)
        if g.regulate_speed:
            v1 = batch_regulated_speed(v1, kappa, g.regulated_min_radius, g.regulated_min_speed)
        v2 = _batch_steering.steering_rate_to(delta, phi, g.servo_gain, g.max_steering_angle)
        return v1, v2

    def batch_reset(self, rows: np.ndarray) -> None:
        """:meth:`reset` for the runs of boolean mask ``rows`` (their next state is searched afresh)."""
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is not None:
            tracker.reset(rows)


STRATEGY = PurePursuit
