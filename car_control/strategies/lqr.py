"""LQR steering on the path-frame error (seed notes "Path-tracking baselines"; PythonRobotics
``lqr_steer_control``; Snider 2009, "Automatic steering methods for autonomous automobile path
tracking", CMU-RI-TR-09-08, Sect. 2.4).

Steers the rear axle (the state's (x, y)). Error state x = (e, e', theta_e, theta_e'): ``e`` the
signed distance to the path (m, left positive), ``theta_e = theta - theta_t`` (rad), and their rates.
The kinematic error model of the rear-axle car (4) is::

    e' = v sin(theta_e),     theta_e' = v tan(delta) / l - v kappa cos(theta_e) / (1 - kappa e)

Linearised about the path (e = theta_e = 0) with the curvature feedforward delta = atan(l kappa) + u,
e' ~ v theta_e and theta_e' ~ (v / l) u. Discretised with the control period dt as PythonRobotics'
``lqr_steer_control`` does (one-step model of the rates)::

    x[k+1] = A x[k] + B u[k],   A = [[1, dt, 0, 0], [0, 0, v, 0], [0, 0, 1, dt], [0, 0, 0, 0]],
                                B = [0, 0, 0, v / l]^T

The law is delta = atan(l kappa) - K x with K = (R + B^T P B)^-1 B^T P A, P the stabilising solution
of the discrete algebraic Riccati equation (DARE) P = Q + A^T P A - A^T P B (R + B^T P B)^-1 B^T P A,
Q = I, R = 1 (seed notes). P is found by the structure-preserving doubling algorithm (quadratic
convergence; numpy only) and K cached per speed. Unlike PythonRobotics (finite differences of the
errors), the rates are taken from the model at the measured state: e' = v sin(theta_e) and
theta_e' = v tan(phi) / l - v kappa cos(theta_e) / (1 - kappa e), with phi clipped to
``max_steering_angle`` (a lagging actuator beyond it would make tan(phi) blow up near pi/2).

Backwards (``speed`` < 0) the same model holds with v < 0 (B and A change sign with v) and the
DARE gives the gain for it. At |v| below ``min_speed`` the model loses controllability (B = 0): the
gain of ``min_speed`` (with the sign of v) is used, reported as guard ``low_speed``.
The per-step rate states make K depend on dt: at dt = 1 ms the rate gains are ~1e-3 s (almost no
damping), at dt = 20 ms ~3e-2 s. With a slow actuator (the ``realistic`` profile: rate limit, lag and
delay together) the 1 ms design falls into a limit cycle on the circle while a 20 ms one converges.
Guard: 1 - kappa e -> 0 is clamped to ``min_margin`` (guard ``curvature_centre``).
The steering rate follows from the servo :func:`car_control.strategies._steering.steering_rate_to`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from car_control.reference.batch_path import BatchPathTracker
from car_control.reference.kinds import ReferenceKind
from car_control.reference.path_coordinates import PathTracker
from car_control.strategies import _batch_steering
from car_control.strategies._steering import SERVO_GAIN, SERVO_GAIN_DOC, clip, steering_rate_to
from car_control.strategies.base import State, Strategy, StrategyOutput, gain


def error_model(speed: float, wheelbase: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the discretised linear error model (module docstring), speed m/s, wheelbase m,
    period s."""
    a = np.array([[1.0, period, 0.0, 0.0],
                  [0.0, 0.0, speed, 0.0],
                  [0.0, 0.0, 1.0, period],
                  [0.0, 0.0, 0.0, 0.0]])
    b = np.array([[0.0], [0.0], [0.0], [speed / wheelbase]])
    return a, b


def solve_dare(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray,
               tol: float = 1e-13, max_iter: int = 100) -> np.ndarray:
    """The stabilising solution P of P = Q + A'PA - A'PB (R + B'PB)^-1 B'PA.

    Doubling algorithm (Anderson 1978, "Second-order convergent algorithms for the steady-state
    Riccati equation", Int. J. Control 28; in its structure-preserving form, Chu, Fan, Lin, Wang 2004,
    Int. J. Control 77): with
    A_0 = A, G_0 = B R^-1 B', H_0 = Q, W = I + G_k H_k::

        A_{k+1} = A_k W^-1 A_k,  G_{k+1} = G_k + A_k W^-1 G_k A_k',  H_{k+1} = H_k + A_k' H_k W^-1 A_k

    H_k -> P quadratically (each step doubles the horizon), so it converges in tens of steps even when
    the closed loop is slow (a 1 ms period), where the plain fixed-point iteration needs 10^5.
    """
    n = a.shape[0]
    ak, gk, hk = a.copy(), b @ np.linalg.solve(r, b.T), q.copy()
    eye = np.eye(n)
    for _ in range(max_iter):
        w = eye + gk @ hk
        w_a = np.linalg.solve(w, ak)
        w_g = np.linalg.solve(w, gk)
        h_new = hk + ak.T @ hk @ w_a
        gk = gk + ak @ w_g @ ak.T
        ak = ak @ w_a
        gk = 0.5 * (gk + gk.T)
        h_new = 0.5 * (h_new + h_new.T)
        done = np.max(np.abs(h_new - hk)) <= tol * max(1.0, np.max(np.abs(h_new)))
        hk = h_new
        if done:
            break
    return hk


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """K = (R + B'PB)^-1 B'PA (1 x 4) with P from :func:`solve_dare`."""
    p = solve_dare(a, b, q, r)
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


@dataclass(frozen=True)
class LqrGains:
    speed: float = gain(1.0, "v: drive speed of the rear axle, m/s (negative: reverses along the path)")
    period: float = gain(0.001, "dt: period the error model is discretised with, s (the run's control period)",
                         minimum=0.0, maximum=1.0, exclusive_minimum=True)
    q_weights: tuple[float, ...] = gain([1.0, 1.0, 1.0, 1.0], "Q = diag(q_weights) on (e, e', theta_e, theta_e')",
                                  minimum=0.0, length=4)
    r_weight: float = gain(1.0, "R: weight on the steering correction, 1/rad^2", minimum=0.0,
                           exclusive_minimum=True)
    min_speed: float = gain(0.05, "below this |v| the gain of this speed is used (guard low_speed), m/s",
                            minimum=0.0, exclusive_minimum=True)
    servo_gain: float = gain(SERVO_GAIN, SERVO_GAIN_DOC, minimum=0.0, exclusive_minimum=True)
    max_steering_angle: float = gain(1.0, "largest steering angle the law asks for, rad (below pi/2)",
                                     minimum=0.0, maximum=1.5, exclusive_minimum=True)
    min_margin: float = gain(0.05, "smallest |1 - kappa e| in the rate of theta_e (guard curvature_centre)",
                             minimum=0.0, maximum=0.5, exclusive_minimum=True)


class Lqr(Strategy):
    """LQR steering: delta = atan(l kappa) - K (e, e', theta_e, theta_e'), K from the DARE (Q = I, R = 1)."""

    name = "lqr"
    Gains = LqrGains
    _reference_kind = ReferenceKind.PATH
    steered_point = "rear_axle"

    def reset(self) -> None:
        self._tracker = PathTracker()
        if not hasattr(self, "_gain_cache"):
            self._gain_cache: dict[float, np.ndarray] = {}

    def gain_at(self, speed: float) -> np.ndarray:
        """K (1 x 4) of the DARE at ``speed`` (m/s), cached per speed."""
        key = round(float(speed), 9)
        k = self._gain_cache.get(key)
        if k is None:
            g = self.gains
            a, b = error_model(key, self.wheelbase, g.period)
            k = lqr_gain(a, b, np.diag(g.q_weights), np.array([[g.r_weight]]))
            self._gain_cache[key] = k
        return k

    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        g = self.gains
        v = g.speed
        pc = self._tracker.coordinates(state, reference, 1.0 if v >= 0 else -1.0)
        e, theta_e, kappa, phi = pc.d, pc.theta_p, pc.c, pc.phi
        guards = []
        margin = 1.0 - kappa * e
        if abs(margin) < g.min_margin:
            margin = math.copysign(g.min_margin, margin) if margin != 0 else g.min_margin
            guards.append("curvature_centre")
        v_model = v
        if abs(v) < g.min_speed:
            v_model = math.copysign(g.min_speed, v) if v != 0 else g.min_speed
            guards.append("low_speed")
        k = self.gain_at(v_model)
        e_rate = v * math.sin(theta_e)
        # The measured angle clipped to the law's steering range: beyond it (a lagging or overshooting
        # actuator) tan(phi) -> inf near pi/2 would turn the small rate gain into a kick.
        phi_model = clip(phi, g.max_steering_angle)
        theta_e_rate = (v * math.tan(phi_model) / self.wheelbase
                        - v * kappa * math.cos(theta_e) / margin)
        x = (e, e_rate, theta_e, theta_e_rate)
        feedback = -float(sum(ki * xi for ki, xi in zip(k[0], x)))
        delta = math.atan(self.wheelbase * kappa) + feedback
        v2 = steering_rate_to(delta, phi, g.servo_gain, g.max_steering_angle)
        diagnostics: dict[str, float | str] = {
            "s": pc.s, "e": e, "e_rate": e_rate, "theta_e": theta_e, "theta_e_rate": theta_e_rate,
            "curvature": kappa, "delta": delta, "feedback": feedback,
            "k_e": float(k[0, 0]), "k_e_rate": float(k[0, 1]), "k_theta": float(k[0, 2]),
            "k_theta_rate": float(k[0, 3]), "segment": float(self._tracker.segment),
            "error_norm": math.hypot(e, theta_e),
        }
        return StrategyOutput(v, v2, diagnostics, guard=" ".join(guards))

    def batch_command(self, t: float, states: np.ndarray, references: Any) -> tuple[np.ndarray, ...]:
        """:meth:`command` for N runs at once (numpy, same formulas and operation order; no diagnostics).

        ``states`` is ``[N, 4]``, ``references`` one :class:`SampledPath` per run (a PathSequence:
        TypeError, the runner then uses :meth:`command`); projection hint per run as the scalar
        :class:`PathTracker`. The gain K depends only on the model speed (a gain, the same for every
        run and step: the DARE is solved once, :meth:`gain_at`), so the feedback is one dot product
        per run, ``delta = atan(l kappa) - K (e, e', theta_e, theta_e')`` (module docstring).

        Returns ``(v1, v2)``, or ``(v1, v2, guards)`` when a guard fired in some run this step, with
        ``guards`` the token -> bool [N] of ``curvature_centre`` and ``low_speed``.
        """
        g = self.gains
        v = g.speed
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is None:
            tracker = self._batch_tracker = BatchPathTracker()
        _s, e, theta_e, phi, kappa, _dc, _ddc = tracker.coordinates(states, references)
        n = len(states)
        margin, centre = _batch_steering.guarded_margin(1.0 - kappa * e, g.min_margin)
        v_model = v
        low = abs(v) < g.min_speed
        if low:
            v_model = math.copysign(g.min_speed, v) if v != 0 else g.min_speed
        k = self.gain_at(v_model)
        k_e, k_e_rate, k_theta, k_theta_rate = (float(ki) for ki in k[0])
        e_rate = v * np.sin(theta_e)
        phi_model = _batch_steering.clip(phi, g.max_steering_angle)
        theta_e_rate = (v * np.tan(phi_model) / self.wheelbase
                        - v * kappa * np.cos(theta_e) / margin)
        feedback = -(k_e * e + k_e_rate * e_rate + k_theta * theta_e + k_theta_rate * theta_e_rate)
        delta = np.arctan(self.wheelbase * kappa) + feedback
        v2 = _batch_steering.steering_rate_to(delta, phi, g.servo_gain, g.max_steering_angle)
        v1 = np.full(n, float(v))
        if low or centre.any():
            return v1, v2, {"curvature_centre": centre, "low_speed": np.full(n, low)}
        return v1, v2

    def batch_reset(self, rows: np.ndarray) -> None:
        """:meth:`reset` for the runs of boolean mask ``rows`` (their next state is searched afresh)."""
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is not None:
            tracker.reset(rows)


STRATEGY = Lqr
