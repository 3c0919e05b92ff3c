"""Stanley path tracking on the front axle (Thrun et al. 2006; Hoffmann et al. 2007; seed notes,
"Path-tracking baselines").

With the front-axle midpoint p_f = (x + l cos theta, y + l sin theta) projected on the path
(tangent angle theta_t, signed distance e_f, positive to the left of the tangent), the steering
angle is::

    delta = theta_e + atan(k e / (k_soft + v)),    theta_e = theta_t - theta,   e = -e_f

theta_e turns the front wheels parallel to the path, the second term steers them towards it
(Hoffmann et al. 2007, eq. (1) with their softening constant k_soft in the denominator, which keeps
the gain finite at low speed). Defaults k = 0.5 (PythonRobotics, seed notes), k_soft = 1 m/s: at
1 m/s the small-error cross-track dynamics is e_f' = -v k/(k_soft + v) e_f, a time constant of
4 s, converged within the circle task's first 20 s. v = |path_speed|, the speed the law drives at.

Steady state on a circle of radius R: the front axle on it (e_f = 0), the front wheels along its
tangent so theta_e = phi, and sin(phi) = l / R (the front axle turns on radius l / sin(phi));
the rear axle then runs inside, on radius sqrt(R^2 - l^2). On any concentric circle theta_e = phi
still holds, so delta = phi requires atan(k e / (k_soft + v)) = 0: the only steady state has e_f = 0.

Forward only: the law is defined for a car driving forward (Hoffmann et al. 2007); ``path_speed``
must be positive (a negative one is refused by name). On a path with cusps the law does not
reverse: after a cusp it turns the car round to drive the next segment forward.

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
from car_control.reference.path_coordinates import PathTracker
from car_control.strategies import _batch_steering
from car_control.strategies._steering import SERVO_GAIN, SERVO_GAIN_DOC, steering_rate_to
from car_control.strategies.base import State, Strategy, StrategyOutput, gain


@dataclass(frozen=True)
class StanleyGains:
    path_speed: float = gain(1.0, "forward speed, m/s (Stanley drives forward only)", minimum=0.0,
                             exclusive_minimum=True)
    k: float = gain(0.5, "cross-track gain k in atan(k e / (k_soft + v)), 1/s", minimum=0.0,
                    exclusive_minimum=True)
    k_soft: float = gain(1.0, "softening speed k_soft in atan(k e / (k_soft + v)), m/s", minimum=0.0,
                         exclusive_minimum=True)
    max_steering_angle: float = gain(1.2, "steering angle the law asks for at most, rad", minimum=0.0,
                                     maximum=1.5, exclusive_minimum=True)
    servo_gain: float = gain(SERVO_GAIN, SERVO_GAIN_DOC, minimum=0.0, exclusive_minimum=True)


def stanley_steering(theta_e: float, cross_track: float, speed: float, k: float, k_soft: float) -> float:
    """delta = theta_e + atan(k e / (k_soft + |v|)) (rad) with ``cross_track`` e = -e_f (m): the
    front axle's distance to the right of the path (Hoffmann et al. 2007)."""
    return theta_e + math.atan(k * cross_track / (k_soft + abs(speed)))


class Stanley(Strategy):
    """Stanley: front wheels along the path tangent plus a bounded cross-track correction."""

    name = "stanley"
    Gains = StanleyGains
    _reference_kind = ReferenceKind.PATH
    steered_point: ClassVar[str] = "front_axle"

    def reset(self) -> None:
        self._tracker = PathTracker()

    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        g = self.gains
        x, y, theta, phi = state
        wb = self.wheelbase  # m
        front = (x + wb * math.cos(theta), y + wb * math.sin(theta), theta, phi)
        pc = self._tracker.coordinates(front, reference, 1.0)
        theta_e = -wrap_angle(pc.theta_p)           # theta_t - theta
        delta = stanley_steering(theta_e, -pc.d, g.path_speed, g.k, g.k_soft)
        v1 = g.path_speed
        v2 = steering_rate_to(delta, phi, g.servo_gain, g.max_steering_angle)
        diagnostics: dict[str, float | str] = {
            "s": pc.s, "d": pc.d, "theta_p": pc.theta_p, "curvature": pc.c, "theta_e": theta_e,
            "delta": delta, "segment": float(self._tracker.segment), "error_norm": abs(pc.d),
        }
        return StrategyOutput(v1, v2, diagnostics)

    def batch_command(self, t: float, states: np.ndarray, references: Any) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`command` for N runs at once (numpy, same formulas and operation order; no diagnostics).

        The front-axle midpoints ``(x + l cos theta, y + l sin theta)`` of the ``[N, 4]`` states are
        projected on each run's :class:`SampledPath` (projection hint per run, as the scalar
        :class:`PathTracker`; a PathSequence: TypeError, the runner then uses :meth:`command`), then
        ``delta = theta_e + atan(k e / (k_soft + v))`` (Hoffmann et al. 2007, eq. (1)).
        """
        g = self.gains
        wb = self.wheelbase
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is None:
            tracker = self._batch_tracker = BatchPathTracker()
        theta = states[:, 2]
        front = np.empty_like(states)
        front[:, 0] = states[:, 0] + wb * np.cos(theta)
        front[:, 1] = states[:, 1] + wb * np.sin(theta)
        front[:, 2:] = states[:, 2:]
        _s, d, theta_p, phi, _c, _dc, _ddc = tracker.coordinates(front, references)
        theta_e = -(np.mod(theta_p + math.pi, 2.0 * math.pi) - math.pi)    # -wrap_angle(theta_p)
        delta = theta_e + np.arctan(g.k * -d / (g.k_soft + abs(g.path_speed)))
        v2 = _batch_steering.steering_rate_to(delta, phi, g.servo_gain, g.max_steering_angle)
        return np.full(len(states), float(g.path_speed)), v2

    def batch_reset(self, rows: np.ndarray) -> None:
        """:meth:`reset` for the runs of boolean mask ``rows`` (their next state is searched afresh)."""
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is not None:
            tracker.reset(rows)


STRATEGY = Stanley
