"""Rear-wheel position feedback (Paden et al. 2016, Sect. V.A; seed notes "Path-tracking baselines").

Steers the rear axle (the state's (x, y)) onto a path. With ``e`` the signed distance of the rear axle
to its projection (m, left of the tangent positive), ``theta_e = theta - theta_t`` the heading error
(rad), ``kappa`` the curvature at the projection (1/m) and ``s`` the ARC LENGTH of the projection,
the kinematic path coordinates are (Paden et al. 2016, eq. (20))::

    s' = v cos(theta_e) / (1 - kappa e),   e' = v sin(theta_e),   theta_e' = omega - kappa s'

and the law (Paden et al. 2016, eq. (24); seed notes) sets the yaw rate omega (rad/s)::

    omega = v kappa cos(theta_e) / (1 - kappa e) - k_theta |v| theta_e - k_e v (sin(theta_e) / theta_e) e

with k_theta = 1, k_e = 0.5 (seed notes). V = e^2 + theta_e^2 / k_e then has
V' = -2 k_theta |v| theta_e^2 / k_e <= 0 for either sign of v, so the law holds backwards too
(``speed`` < 0: the car reverses along the path, the progress along it goes down).
Differences from PythonRobotics' ``rear_wheel_feedback`` (which the issue warns about): the path
parameter here is the arc length of :class:`car_control.reference.path.SampledPath`, ``e`` the
signed distance (not its square), and sin(x)/x is taken as 1 at x = 0 (no zero-steer case).

Yaw rate to steering for the rear-axle model (4): omega = v tan(phi) / l, so the wanted angle is
phi_des = atan(l omega / v). The division by v is avoided: omega / v (a curvature, 1/m) is computed
directly, so v -> 0 never divides (at v = 0 sign(v) is taken as +1). The steering rate follows from
the baselines' servo :func:`car_control.strategies._steering.steering_rate_to`.

Guard: 1 - kappa e -> 0 (rear axle at the path's centre of curvature) is clamped to ``min_margin``
(keeping its sign) and reported as guard ``curvature_centre``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from car_control.reference.batch_path import BatchPathTracker
from car_control.reference.kinds import ReferenceKind
from car_control.reference.path_coordinates import PathTracker
from car_control.strategies._steering import SERVO_GAIN, SERVO_GAIN_DOC, steering_rate_to
from car_control.strategies.base import State, Strategy, StrategyOutput, gain


def sinc(x: float) -> float:
    """sin(x) / x, equal to 1 at x = 0 (series below 1e-4: error < 1e-17)."""
    return 1.0 - x * x / 6.0 if abs(x) < 1e-4 else math.sin(x) / x


@dataclass(frozen=True)
class RearWheelFeedbackGains:
    speed: float = gain(1.0, "v: drive speed of the rear axle, m/s (negative: reverses along the path)")
    k_theta: float = gain(1.0, "k_theta: yaw rate per radian of heading error per m/s, 1/m (Paden et al. 2016)",
                          minimum=0.0, exclusive_minimum=True)
    k_e: float = gain(0.5, "k_e: yaw rate per metre of lateral error per m/s, 1/m^2 (Paden et al. 2016)",
                      minimum=0.0, exclusive_minimum=True)
    servo_gain: float = gain(SERVO_GAIN, SERVO_GAIN_DOC, minimum=0.0, exclusive_minimum=True)
    max_steering_angle: float = gain(1.0, "largest steering angle the law asks for, rad (below pi/2)",
                                     minimum=0.0, maximum=1.5, exclusive_minimum=True)
    min_margin: float = gain(0.05, "smallest |1 - kappa e| in the feedforward (guard curvature_centre)",
                             minimum=0.0, maximum=0.5, exclusive_minimum=True)


class RearWheelFeedback(Strategy):
    """Rear-wheel feedback (Paden et al. 2016): omega = v k cos(te)/(1 - k e) - k_t |v| te - k_e v sinc(te) e."""

    name = "rear_wheel_feedback"
    Gains = RearWheelFeedbackGains
    _reference_kind = ReferenceKind.PATH
    steered_point = "rear_axle"

    def reset(self) -> None:
        self._tracker = PathTracker()

    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        g = self.gains
        v = g.speed
        pc = self._tracker.coordinates(state, reference, 1.0 if v >= 0 else -1.0)
        e, theta_e, kappa = pc.d, pc.theta_p, pc.c
        margin = 1.0 - kappa * e
        guard = ""
        if abs(margin) < g.min_margin:
            margin = math.copysign(g.min_margin, margin) if margin != 0 else g.min_margin
            guard = "curvature_centre"
        sign_v = 1.0 if v >= 0 else -1.0
        # omega / v, 1/m: the curvature the law asks the rear axle to drive (no division by v).
        curvature = (kappa * math.cos(theta_e) / margin - g.k_theta * sign_v * theta_e
                     - g.k_e * sinc(theta_e) * e)
        phi_des = math.atan(self.wheelbase * curvature)
        v2 = steering_rate_to(phi_des, pc.phi, g.servo_gain, g.max_steering_angle)
        diagnostics: dict[str, float | str] = {
            "s": pc.s, "e": e, "theta_e": theta_e, "curvature": kappa, "omega": v * curvature,
            "phi_des": phi_des, "segment": float(self._tracker.segment),
            "error_norm": math.hypot(e, theta_e),
        }
        return StrategyOutput(v, v2, diagnostics, guard=guard)

    def batch_command(self, t: float, states: np.ndarray, references: Any
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """:meth:`command` for N runs at once (numpy, same formulas and operation order; no diagnostics;
        the guard ``curvature_centre`` as a row mask).

        ``states`` is ``[N, 4]``, ``references`` one :class:`SampledPath` per run (a PathSequence:
        TypeError, the runner then uses :meth:`command`). Each run keeps its projection hint as the
        scalar :class:`PathTracker` does; :meth:`batch_reset` forgets it for refused rows.
        """
        g = self.gains
        v = g.speed
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is None:
            tracker = self._batch_tracker = BatchPathTracker()
        _s, e, theta_e, phi, kappa, _dc, _ddc = tracker.coordinates(states, references)
        margin = 1.0 - kappa * e
        small = np.abs(margin) < g.min_margin
        margin = np.where(small, np.where(margin != 0, np.copysign(g.min_margin, margin), g.min_margin), margin)
        sign_v = 1.0 if v >= 0 else -1.0
        with np.errstate(invalid="ignore", divide="ignore"):
            sinc_e = np.where(np.abs(theta_e) < 1e-4, 1.0 - theta_e * theta_e / 6.0, np.sin(theta_e) / theta_e)
        curvature = (kappa * np.cos(theta_e) / margin - g.k_theta * sign_v * theta_e
                     - g.k_e * sinc_e * e)
        phi_des = np.arctan(self.wheelbase * curvature)
        limit = g.max_steering_angle
        v2 = g.servo_gain * (np.maximum(-limit, np.minimum(limit, phi_des)) - phi)
        return np.full(len(states), float(v)), v2, {"curvature_centre": small}

    def batch_reset(self, rows: np.ndarray) -> None:
        """:meth:`reset` for the runs of boolean mask ``rows`` (their next state is searched afresh)."""
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is not None:
            tracker.reset(rows)


STRATEGY = RearWheelFeedback
