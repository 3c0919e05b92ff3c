"""Trajectory tracking by approximate linearisation on the chained form, eqs. (28)-(30) (pure).

With the chained reference (26) and errors ``x~ = x_d - x`` (Sect. 3.2), the applied chained input is

    ``u1 = u_d1 + k1 x~1``,  ``u2 = u_d2 + k2 x~2 + (k3/u_d1) x~3 + (k4/u_d1^2) x~4``   (28)-(29)

(the chapter's ``u = u_d + u~`` has the sign of u~ reversed w.r.t. its own definition of x~; see
seed-notes). Gains from the eigenvalues of the linearised error dynamics: ``k1 = lambda1``,
``k2 = lambda2 + 2 zeta omega_n``, ``k3 = omega_n^2 + 2 zeta omega_n lambda2``, ``k4 = omega_n^2 lambda2``
(chapter, Figs. 5-7: 5, 5, 5, 1 -> k = 5, 15, 75, 125: four eigenvalues at -5).
Variant ``input_scaled`` (30): three eigenvalues at ``-alpha |u_d1|``, i.e.
``u2 = u_d2 + 3 alpha |u_d1| x~2 + 3 alpha^2 u_d1 x~3 + alpha^3 |u_d1| x~4``, which goes to the
feedforward when the reference stops. The car inputs come from (9).

Guards: the car's heading near +-pi/2 (chained form undefined) is clamped to ``|cos theta| >=
chained_margin`` (guard ``chained_singularity``); the reference's ``xd' = 0`` likewise
(``reference_chained_singularity``); in (29) ``|u_d1|`` is floored at ``min_reference_speed``
(guard ``reference_speed``); the steering angle is kept below pi/2 - 1e-6 for tan(phi).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from car_control.chained import STEERING_MARGIN, chained_inputs_to_car, guarded_chained_state
from car_control.reference.flat_output import car_reference, chained_reference, tracking_errors
from car_control.reference.kinds import ReferenceKind
from car_control.strategies._batch_chained import distinct_references
from car_control.strategies.base import State, Strategy, StrategyOutput, choice, gain


@dataclass(frozen=True)
class Gains:
    lambda1: float = gain(5.0, "eigenvalue -lambda1 of the x1 error (k1 = lambda1), 1/s", minimum=0.0,
                          exclusive_minimum=True)
    lambda2: float = gain(5.0, "real eigenvalue -lambda2 of the (x2, x3, x4) error, 1/s", minimum=0.0,
                          exclusive_minimum=True)
    omega_n: float = gain(5.0, "modulus of the complex eigenvalue pair, rad/s", minimum=0.0,
                          exclusive_minimum=True)
    zeta: float = gain(1.0, "damping of the complex eigenvalue pair (chapter: 0 < zeta <= 1)",
                       minimum=0.0, exclusive_minimum=True)
    variant: str = choice("eigenvalue", ("eigenvalue", "input_scaled"),
                          "eigenvalue: (29) with constant eigenvalues; input_scaled: (30), three "
                          "eigenvalues at -alpha |u_d1|")
    alpha: float = gain(5.0, "input-scaled variant (30): eigenvalues at -alpha |u_d1|, 1/m",
                        minimum=0.0, exclusive_minimum=True)
    min_reference_speed: float = gain(1e-3, "floor of |u_d1| in the 1/u_d1 terms of (29), m/s",
                                      minimum=0.0, exclusive_minimum=True)
    chained_margin: float = gain(0.05, "smallest |cos(theta)| used in the chained transform (8)-(9)",
                                 minimum=0.0, maximum=1.0, exclusive_minimum=True)


def eigenvalue_gains(lambda1: float, lambda2: float, omega_n: float, zeta: float) -> tuple[float, float, float, float]:
    """Sect. 3.2: (k1, k2, k3, k4) for eigenvalues -lambda1, -lambda2 and the pair (omega_n, zeta)."""
    return (lambda1, lambda2 + 2.0 * zeta * omega_n, omega_n * omega_n + 2.0 * zeta * omega_n * lambda2,
            omega_n * omega_n * lambda2)


class ApproximateLinearization(Strategy):
    """Eqs. (28)-(29) (or (30)) on the chained form (8), applied through (9)."""

    name = "approximate_linearization"
    Gains = Gains
    _reference_kind = ReferenceKind.TRAJECTORY

    def reset(self) -> None:
        g = self.gains
        self._k = eigenvalue_gains(g.lambda1, g.lambda2, g.omega_n, g.zeta)

    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        g = self.gains
        wheelbase = self.wheelbase
        sample = reference.sample(t)
        guards = []
        ref = chained_reference(sample, wheelbase)
        if ref.guard:
            guards.append("reference_" + ref.guard)
        (x1, x2, x3, x4), theta_c, phi_c, state_guards = guarded_chained_state(state, wheelbase, g.chained_margin)
        guards += state_guards
        e1, e2, e3, e4 = ref.x1 - x1, ref.x2 - x2, ref.x3 - x3, ref.x4 - x4
        ud1, ud2 = ref.u1, ref.u2
        k1, k2, k3, k4 = self._k
        u1 = ud1 + k1 * e1                                                   # (28)
        if g.variant == "input_scaled":                                      # (30)
            a = g.alpha
            s = abs(ud1)
            u2 = ud2 + 3.0 * a * s * e2 + 3.0 * a * a * ud1 * e3 + a * a * a * s * e4
        else:                                                                # (29)
            u = ud1
            if abs(u) < g.min_reference_speed:
                u = math.copysign(g.min_reference_speed, u) if u != 0.0 else g.min_reference_speed
                guards.append("reference_speed")
            u2 = ud2 + k2 * e2 + k3 / u * e3 + k4 / (u * u) * e4
        v1, v2 = chained_inputs_to_car(u1, u2, theta_c, phi_c, wheelbase)    # (9)
        car_ref = car_reference(sample, wheelbase)
        diagnostics: dict[str, float | str] = tracking_errors(state, car_ref)
        diagnostics.update({"e1": e1, "e2": e2, "e3": e3, "e4": e4, "u1": u1, "u2": u2,
                            "u_d1": ud1, "u_d2": ud2, "v_d1": car_ref.v1, "v_d2": car_ref.v2})
        return StrategyOutput(v1, v2, diagnostics, guard=" ".join(guards))

    def batch_command(self, t: float, states: np.ndarray, references: Any
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """:meth:`command` for N runs at once (numpy, same formulas and operation order; no diagnostics).

        ``states`` is ``[N, 4]``; ``references`` one trajectory per run (a sequence of length N; runs
        holding the same object share one sample). The law has no internal state, so runs need no
        reset. Returns ``(v1[N], v2[N], guards)`` before the input guard (see :mod:`car_tools.batch_run`);
        ``guards`` maps each guard token of :meth:`command` to the rows it applies to.
        """
        g = self.gains
        wheelbase = self.wheelbase
        objects, index = distinct_references(self, references)
        rows = []
        ref_guards: list[str] = []
        for reference in objects:   # one sample per distinct reference
            r = chained_reference(reference.sample(t), wheelbase)
            rows.append((r.x1, r.x2, r.x3, r.x4, r.u1, r.u2))
            ref_guards.append(r.guard)
        ref = np.array(rows)[index]
        guards: dict[str, np.ndarray] = {}
        for j, token in enumerate(ref_guards):
            if token:
                key = "reference_" + token
                guards[key] = guards.get(key, np.zeros(len(index), dtype=bool)) | (index == j)
        x, y, theta, phi = states[:, 0], states[:, 1], states[:, 2], states[:, 3]
        # clamp_heading_for_chained
        m = g.chained_margin
        c = np.cos(theta)
        moved = ~(np.abs(c) >= m)
        if moved.any():
            sgn = np.where(np.sin(theta) >= 0, 1.0, -1.0)
            theta_m = np.arctan2(sgn * math.sqrt(1.0 - m * m), np.where(c >= 0, m, -m))
            theta = np.where(moved, theta_m, theta)
            guards["chained_singularity"] = moved
        # clamp_steering
        limit = 0.5 * math.pi - STEERING_MARGIN
        inside = np.abs(phi) <= limit
        if not inside.all():
            guards["steering_singularity"] = ~inside
        phi = np.where(inside, phi, np.copysign(limit, phi))
        # to_chained (8)
        c = np.cos(theta)
        x1, x2, x3, x4 = x, np.tan(phi) / (wheelbase * c * c * c), np.tan(theta), y
        e1, e2, e3, e4 = ref[:, 0] - x1, ref[:, 1] - x2, ref[:, 2] - x3, ref[:, 3] - x4
        ud1, ud2 = ref[:, 4], ref[:, 5]
        k1, k2, k3, k4 = self._k
        u1 = ud1 + k1 * e1                                                   # (28)
        if g.variant == "input_scaled":                                      # (30)
            a = g.alpha
            s = np.abs(ud1)
            u2 = ud2 + 3.0 * a * s * e2 + 3.0 * a * a * ud1 * e3 + a * a * a * s * e4
        else:                                                                # (29)
            mr = g.min_reference_speed
            slow = np.abs(ud1) < mr
            if slow.any():
                guards["reference_speed"] = slow
            u = np.where(slow, np.where(ud1 != 0.0, np.copysign(mr, ud1), mr), ud1)
            u2 = ud2 + k2 * e2 + k3 / u * e3 + k4 / (u * u) * e4
        # chained_inputs_to_car (9)
        sp, cp = np.sin(phi), np.cos(phi)
        v1 = u1 / c
        v2 = -3.0 * np.sin(theta) * sp * sp * u1 / (wheelbase * c * c) + wheelbase * c * c * c * cp * cp * u2
        return v1, v2, guards


STRATEGY = ApproximateLinearization
