"""Trajectory tracking by input-output linearisation via static feedback, eqs. (35)-(37) (pure).

Output: the point ``P = (x + l cos(theta) + Delta cos(theta + phi), y + l sin(theta) + Delta sin(theta + phi))``
(35), a distance ``Delta != 0`` ahead of the front wheel along its heading. Its velocity is
``z' = A(theta, phi) v`` with

    ``A = [[cos(theta) - tan(phi)(sin(theta) + Delta sin(theta+phi)/l), -Delta sin(theta+phi)],
           [sin(theta) + tan(phi)(cos(theta) + Delta cos(theta+phi)/l),  Delta cos(theta+phi)]]``,

``det A = Delta / cos(phi)`` (never zero for Delta != 0), and ``v = A^-1 r`` with
``r_i = zd_i' + k_pi (zd_i - z_i)`` (37): the output error decays as ``exp(-k_pi t)``; theta and phi
follow the internal dynamics (36).

The reference for P (Sect. 3.3.1, third remark) is computed in closed form from the rear-axle flat
output: ``z_d = P(x_d, y_d, theta_d, phi_d)`` with (21)-(23) and ``z_d' = A(theta_d, phi_d) (v_d1, v_d2)``
(24), which is what forward integration of the reference car would give.

Forward motion only: with Delta > 0 the internal dynamics (36) are stable along forward references
(measured: sinusoid and circle converge); along backward references they are unstable for every
Delta tried (+-0.5, -0.12..-0.3 with l = 0.1: the steering angle winds up), like a pushed trailer. Guards: phi near
+-pi/2 (tan(phi) and 1/det A) is limited to pi/2 - 1e-6 (``steering_singularity``); a reference at
rest without a path parameterisation is reported (``reference_zero_velocity``).
Batch path: :meth:`StaticFeedbackLinearization.batch_command` (N runs at once, for
:mod:`car_tools.batch_run`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from car_control.chained import STEERING_MARGIN, clamp_steering
from car_control.reference.flat_output import car_reference, tracking_errors
from car_control.reference.kinds import ReferenceKind
from car_control.strategies._batch_chained import clamp_steerings, distinct_references, per_run
from car_control.strategies.base import State, Strategy, StrategyOutput, gain


@dataclass(frozen=True)
class Gains:
    delta: float = gain(0.5, "Delta: distance of the output point P ahead of the front wheel, m "
                        "(35); > 0 for forward motion", nonzero=True)
    k_p1: float = gain(2.0, "proportional gain on the x error of P (37), 1/s", minimum=0.0, exclusive_minimum=True)
    k_p2: float = gain(2.0, "proportional gain on the y error of P (37), 1/s", minimum=0.0, exclusive_minimum=True)


def output_point(x: float, y: float, theta: float, phi: float, wheelbase: float, delta: float) -> tuple[float, float]:
    """Eq. (35): the point P."""
    return (x + wheelbase * math.cos(theta) + delta * math.cos(theta + phi),
            y + wheelbase * math.sin(theta) + delta * math.sin(theta + phi))


def decoupling_matrix(theta: float, phi: float, wheelbase: float, delta: float
                      ) -> tuple[float, float, float, float]:
    """A(theta, phi) of z' = A v, row-major (a11, a12, a21, a22); det = delta/cos(phi)."""
    tp = math.tan(phi)
    s, c = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(theta + phi), math.cos(theta + phi)
    return (c - tp * (s + delta * sp / wheelbase), -delta * sp,
            s + tp * (c + delta * cp / wheelbase), delta * cp)


class StaticFeedbackLinearization(Strategy):
    """Eqs. (35)-(37): v = A^-1(theta, phi) r."""

    name = "static_feedback_linearization"
    Gains = Gains
    _reference_kind = ReferenceKind.TRAJECTORY

    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        g = self.gains
        ell, d = self.wheelbase, g.delta
        sample = reference.sample(t)
        ref = car_reference(sample, ell)
        guards = ["reference_" + ref.guard] if ref.guard else []
        x, y, theta, phi = state
        phi_c, limited = clamp_steering(phi, STEERING_MARGIN)
        if limited:
            guards.append("steering_singularity")
        zd1, zd2 = output_point(ref.x, ref.y, ref.theta, ref.phi, ell, d)
        b11, b12, b21, b22 = decoupling_matrix(ref.theta, ref.phi, ell, d)
        dzd1 = b11 * ref.v1 + b12 * ref.v2
        dzd2 = b21 * ref.v1 + b22 * ref.v2
        z1, z2 = output_point(x, y, theta, phi_c, ell, d)
        r1 = dzd1 + g.k_p1 * (zd1 - z1)                                     # (37)
        r2 = dzd2 + g.k_p2 * (zd2 - z2)
        a11, a12, a21, a22 = decoupling_matrix(theta, phi_c, ell, d)
        det = d / math.cos(phi_c)
        v1 = (a22 * r1 - a12 * r2) / det
        v2 = (-a21 * r1 + a11 * r2) / det
        diagnostics: dict[str, float | str] = tracking_errors(state, ref)
        diagnostics.update({"ez1": zd1 - z1, "ez2": zd2 - z2, "r1": r1, "r2": r2, "det_a": det,
                            "v_d1": ref.v1, "v_d2": ref.v2})
        return StrategyOutput(v1, v2, diagnostics, guard=" ".join(guards))

    def batch_command(self, t: float, states: np.ndarray, references: Sequence[Any]
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """:meth:`command` for N runs at once: ``(v1[N], v2[N], guards)`` (numpy, same formulas and
        operation order as (35)-(37); no diagnostics). The law keeps no state between calls.

        The reference terms (z_d, z_d' by (21)-(24), (35)) are computed once per distinct reference
        by the scalar functions; the state terms elementwise.
        """
        g = self.gains
        ell, d = self.wheelbase, g.delta
        objects, index = distinct_references(self, references)
        rows, tokens = [], []
        for reference in objects:   # one sample per distinct reference
            ref = car_reference(reference.sample(t), ell)
            zd1, zd2 = output_point(ref.x, ref.y, ref.theta, ref.phi, ell, d)
            b11, b12, b21, b22 = decoupling_matrix(ref.theta, ref.phi, ell, d)
            rows.append((zd1, zd2, b11 * ref.v1 + b12 * ref.v2, b21 * ref.v1 + b22 * ref.v2))
            tokens.append("reference_" + ref.guard if ref.guard else "")
        zd = per_run(rows, index)
        x, y, theta = states[:, 0], states[:, 1], states[:, 2]
        phi_c, limited = clamp_steerings(states[:, 3])
        s, c = np.sin(theta), np.cos(theta)
        sp, cp = np.sin(theta + phi_c), np.cos(theta + phi_c)
        z1 = x + ell * c + d * cp                                                   # (35)
        z2 = y + ell * s + d * sp
        r1 = zd[:, 2] + g.k_p1 * (zd[:, 0] - z1)                                     # (37)
        r2 = zd[:, 3] + g.k_p2 * (zd[:, 1] - z2)
        tp = np.tan(phi_c)
        a11, a12 = c - tp * (s + d * sp / ell), -d * sp
        a21, a22 = s + tp * (c + d * cp / ell), d * cp
        det = d / np.cos(phi_c)
        v1 = (a22 * r1 - a12 * r2) / det
        v2 = (-a21 * r1 + a11 * r2) / det
        guards = {"steering_singularity": limited}
        for token in set(tokens) - {""}:
            guards[token] = np.isin(index, [j for j, tok in enumerate(tokens) if tok == token])
        return v1, v2, guards


STRATEGY = StaticFeedbackLinearization
