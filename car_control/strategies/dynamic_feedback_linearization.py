"""Trajectory tracking by full-state linearisation via dynamic feedback, Sect. 3.3.2 (pure).

Three forms (option ``form``), all with output ``z = (x, y)`` of the rear-axle midpoint and
``r_i = zd_i''' + k_a (zd_i'' - z_i'') + k_v (zd_i' - z_i') + k_p (zd_i - z_i)`` (43) (third
derivative of the reference, same gains on both channels; chapter: 15, 75, 125, poles at -5 triple):

- ``chained`` (42)-(44), on the chained form (8): ``u1 = xi1``,
  ``u2 = (r2 - x3 r1 - 3 x2 xi1 xi2)/xi1^2``, ``xi1' = xi2``, ``xi2' = r1``, with
  ``z' = (xi1, x3 xi1)``, ``z'' = (xi2, x2 xi1^2 + x3 xi2)``; car inputs by (9).
- ``general``: Proposition 1 / (50) on the (2,n) chained form via
  :class:`car_control.chained_general.ChainedOutputMap` with n = 4; gives the same closed loop as
  ``chained`` (to rounding), through the general-n machinery.
- ``car`` (51)-(52), on the car model directly: ``v1 = xi1``,
  ``v2 = -3 xi2 cos^2(phi) tan(phi)/xi1 - l r1 cos^2(phi) sin(theta)/xi1^2 + l r2 cos^2(phi) cos(theta)/xi1^2``,
  ``xi1' = xi2``, ``xi2' = xi1^3 tan^2(phi)/l^2 + r1 cos(theta) + r2 sin(theta)``, with
  ``z' = xi1 (cos, sin)``,
  ``z'' = (-xi1^2 tan(phi) sin(theta)/l + xi2 cos(theta), xi1^2 tan(phi) cos(theta)/l + xi2 sin(theta))``.
  No chained-form singularity (works at any heading, forward or backward).

Compensator (xi1, xi2): on the first call it is initialised (``xi_init``): ``reference`` takes the
values that reproduce the reference exactly (chained: ``xi = (xd', xd'')``, (44); car:
``xi = (v_d1, v_d1')``, (52)); ``xi0`` takes the gain ``xi0`` (chapter Fig. 9: (1, 0)). Between calls
it integrates exactly for the input held since the previous call (``dt`` = elapsed sim time):
``xi1 += xi2 dt + a dt^2/2``, ``xi2 += a dt`` with ``a`` the xi2' computed at the previous call.
A call at an earlier time than the previous one re-initialises it; :meth:`reset` clears it.

Singularity xi1 = 0 (the decoupling matrix of (40)/(49) is singular): when ``|xi1| <
xi1_threshold`` xi1 is reset (Sect. 3.3.2: "reset the state xi1 whenever its value falls below a
given threshold"), by ``xi1_reset``: ``threshold`` sets it to the threshold with the sign of xi1 (the
reference's direction if xi1 = 0); ``reference`` sets it to the reference's u_d1 (or v_d1), unless
that is itself below the threshold, when the threshold rule applies. Guard ``xi1_reset``. The
chained forms also guard theta near +-pi/2 (``chained_singularity``), all forms phi near pi/2.

Batch path (:meth:`DynamicFeedbackLinearization.batch_command`, for :mod:`car_tools.batch_run`):
the ``car`` and ``chained`` forms for N runs at once, each run with its own compensator;
``general`` raises NotImplementedError (its runs go to the scalar runner).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from car_control.chained import STEERING_MARGIN, chained_inputs_to_car, clamp_steering, guarded_chained_state
from car_control.chained_general import ChainedOutputMap, advance_integrator_chain
from car_control.reference.flat_output import car_reference, tracking_errors
from car_control.reference.kinds import ReferenceKind
from car_control.strategies._batch_chained import (
    chained_inputs_to_cars,
    clamp_steerings,
    distinct_references,
    guarded_chained_states,
    libm_pow,
    per_run,
)
from car_control.strategies.base import State, Strategy, StrategyOutput, choice, gain


@dataclass(frozen=True)
class Gains:
    form: str = choice("chained", ("chained", "car", "general"),
                       "chained: (42)-(44) on the chained form; car: (51)-(52) on the car model; "
                       "general: Proposition 1 (50) on the (2,n) chained form with n = 4")
    k_a: float = gain(15.0, "gain on the acceleration error in (43), 1/s", minimum=0.0, exclusive_minimum=True)
    k_v: float = gain(75.0, "gain on the velocity error in (43), 1/s^2", minimum=0.0, exclusive_minimum=True)
    k_p: float = gain(125.0, "gain on the position error in (43), 1/s^3", minimum=0.0, exclusive_minimum=True)
    xi_init: str = choice("reference", ("reference", "xi0"),
                          "initial compensator state: reference (exact reproduction, (44)/(52)) or the gain xi0")
    xi0: tuple[float, float] = gain((1.0, 0.0), "initial (xi1 m/s, xi2 m/s^2) when xi_init = xi0 "
                                    "(chapter Fig. 9: (1, 0))", length=2)
    xi1_threshold: float = gain(0.05, "|xi1| below which xi1 is reset, m/s", minimum=0.0, exclusive_minimum=True)
    xi1_reset: str = choice("threshold", ("threshold", "reference"),
                            "value xi1 is reset to: the threshold (with xi1's sign) or the reference's u_d1/v_d1")
    chained_margin: float = gain(0.05, "smallest |cos(theta)| used in the chained transform (8)-(9)",
                                 minimum=0.0, maximum=1.0, exclusive_minimum=True)


class DynamicFeedbackLinearization(Strategy):
    """Eqs. (42)-(44), (50) with n = 4, or (51)-(52), with the exact held-input compensator update."""

    name = "dynamic_feedback_linearization"
    Gains = Gains
    _reference_kind = ReferenceKind.TRAJECTORY

    def reset(self) -> None:
        self._xi: list[float] | None = None
        self._xi_rate = 0.0          # xi2' held since the previous call
        self._t_prev = 0.0
        self._map = ChainedOutputMap(4) if self.gains.form == "general" else None

    @property
    def compensator_state(self) -> tuple[float, float] | None:
        """(xi1, xi2) after the last call, or None before the first."""
        return None if self._xi is None else (self._xi[0], self._xi[1])

    # -- compensator ----------------------------------------------------------------------------
    def _initial_xi(self, sample: Any, ref_speed: float, ref_accel: float) -> list[float]:
        if self.gains.xi_init == "xi0":
            return [float(self.gains.xi0[0]), float(self.gains.xi0[1])]
        return [ref_speed, ref_accel]

    def _advance(self, t: float, sample: Any, ref_speed: float, ref_accel: float) -> None:
        if self._xi is None or t < self._t_prev:
            self._xi = self._initial_xi(sample, ref_speed, ref_accel)
        elif t > self._t_prev:
            self._xi = advance_integrator_chain(self._xi, self._xi_rate, t - self._t_prev)
        self._t_prev = t

    def _threshold(self, ref_speed: float, direction: int) -> bool:
        g = self.gains
        xi1 = self._xi[0]
        if abs(xi1) >= g.xi1_threshold:
            return False
        if g.xi1_reset == "reference" and abs(ref_speed) >= g.xi1_threshold:
            self._xi[0] = ref_speed
        else:
            sign = (1.0 if xi1 > 0 else -1.0) if xi1 != 0.0 else (1.0 if direction >= 0 else -1.0)
            self._xi[0] = sign * g.xi1_threshold
        return True

    # -- the law --------------------------------------------------------------------------------
    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        sample = reference.sample(t)
        if self.gains.form == "car":
            return self._car(t, state, sample)
        return self._chained(t, state, sample)

    def _r(self, zd: tuple[float, float, float, float], z: tuple[float, float, float]) -> float:
        g = self.gains
        return zd[3] + g.k_a * (zd[2] - z[2]) + g.k_v * (zd[1] - z[1]) + g.k_p * (zd[0] - z[0])  # (43)

    def _chained(self, t: float, state: State, s: Any) -> StrategyOutput:
        g = self.gains
        wheelbase = self.wheelbase
        guards = []
        self._advance(t, s, s.dx, s.ddx)                         # (44) at t0: xi = (xd', xd'')
        if self._threshold(s.dx, s.direction):
            guards.append("xi1_reset")
        xc, theta_c, phi_c, state_guards = guarded_chained_state(state, wheelbase, g.chained_margin)
        guards += state_guards
        xi1, xi2 = self._xi
        if self._map is None:                                     # (44)
            z1 = (xc[0], xi1, xi2)
            z2 = (xc[3], xc[2] * xi1, xc[1] * xi1 * xi1 + xc[2] * xi2)
        else:                                                     # (48), n = 4
            z1l, z2l = self._map.output_derivatives(xc, self._xi)
            z1, z2 = tuple(z1l), tuple(z2l)
        r1 = self._r((s.x, s.dx, s.ddx, s.dddx), z1)
        r2 = self._r((s.y, s.dy, s.ddy, s.dddy), z2)
        if self._map is None:                                     # (42)
            u1 = xi1
            u2 = (r2 - xc[2] * r1 - 3.0 * xc[1] * xi1 * xi2) / (xi1 * xi1)
            self._xi_rate = r1
        else:                                                     # (50)
            u1, u2, self._xi_rate = self._map.control(xc, self._xi, r1, r2)
        v1, v2 = chained_inputs_to_car(u1, u2, theta_c, phi_c, wheelbase)  # (9)
        return self._output(state, s, v1, v2, guards, {"u1": u1, "u2": u2, "r1": r1, "r2": r2})

    def _car(self, t: float, state: State, s: Any) -> StrategyOutput:
        ell = self.wheelbase
        guards = []
        ref = car_reference(s, ell)
        # (52) at t0: xi1 = v_d1, xi2 = v_d1' = (xd' xd'' + yd' yd'')/v_d1.
        accel = (s.dx * s.ddx + s.dy * s.ddy) / ref.v1 if ref.v1 != 0.0 else 0.0
        self._advance(t, s, ref.v1, accel)
        if self._threshold(ref.v1, s.direction):
            guards.append("xi1_reset")
        x, y, theta, phi = state
        phi_c, limited = clamp_steering(phi, STEERING_MARGIN)
        if limited:
            guards.append("steering_singularity")
        xi1, xi2 = self._xi
        c, sn = math.cos(theta), math.sin(theta)
        tp = math.tan(phi_c)
        cp2 = math.cos(phi_c) ** 2
        z1 = (x, xi1 * c, -xi1 * xi1 * tp * sn / ell + xi2 * c)    # (52)
        z2 = (y, xi1 * sn, xi1 * xi1 * tp * c / ell + xi2 * sn)
        r1 = self._r((s.x, s.dx, s.ddx, s.dddx), z1)
        r2 = self._r((s.y, s.dy, s.ddy, s.dddy), z2)
        v1 = xi1                                                    # (51)
        v2 = (-3.0 * xi2 * cp2 * tp / xi1 - ell * r1 * cp2 * sn / (xi1 * xi1)
              + ell * r2 * cp2 * c / (xi1 * xi1))
        self._xi_rate = xi1 * xi1 * xi1 * tp * tp / (ell * ell) + r1 * c + r2 * sn
        return self._output(state, s, v1, v2, guards, {"r1": r1, "r2": r2}, ref)

    def _output(self, state: State, s: Any, v1: float, v2: float, guards: list[str],
                extra: dict[str, float], ref: Any = None) -> StrategyOutput:
        ref = ref if ref is not None else car_reference(s, self.wheelbase)
        diagnostics: dict[str, float | str] = tracking_errors(state, ref)
        diagnostics.update(extra)
        diagnostics.update({"xi1": self._xi[0], "xi2": self._xi[1], "v_d1": ref.v1, "v_d2": ref.v2})
        if not all(math.isfinite(v) for v in (self._xi[0], self._xi[1], self._xi_rate)):
            # Never carry a non-finite compensator state into the next call.
            self._xi = None
            guards.append("compensator_non_finite")
            return StrategyOutput(0.0, 0.0, {k: v for k, v in diagnostics.items() if math.isfinite(v)},
                                  guard=" ".join(guards))
        return StrategyOutput(v1, v2, diagnostics, guard=" ".join(guards))

    # -- the batch path (N runs at once, numpy) ---------------------------------------------------
    def batch_command(self, t: float, states: np.ndarray, references: Sequence[Any]
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """:meth:`command` for N runs at once: ``(v1[N], v2[N], guards)`` (numpy, same formulas and
        operation order as (42)-(44) / (51)-(52); no diagnostics).

        Each run keeps its compensator (xi1, xi2), the held xi2' and the previous time, updated as
        :meth:`_advance` / :meth:`_threshold` do; :meth:`batch_reset` forgets them. The ``general``
        form (Proposition 1) has no batch path: NotImplementedError (the runner then uses
        :meth:`command`).
        """
        g = self.gains
        if g.form == "general":
            raise NotImplementedError("dynamic_feedback_linearization form general has no batch path")
        ell = self.wheelbase
        objects, index = distinct_references(self, references)
        rows = []
        for reference in objects:   # one sample per distinct reference
            s = reference.sample(t)
            if g.form == "car":
                speed = car_reference(s, ell).v1
                accel = (s.dx * s.ddx + s.dy * s.ddy) / speed if speed != 0.0 else 0.0   # (52) at t0
            else:
                speed, accel = s.dx, s.ddx                                               # (44) at t0
            rows.append((s.x, s.dx, s.ddx, s.dddx, s.y, s.dy, s.ddy, s.dddy, float(s.direction), speed, accel))
        ref = per_run(rows, index)
        zd1, zd2 = (ref[:, 0], ref[:, 1], ref[:, 2], ref[:, 3]), (ref[:, 4], ref[:, 5], ref[:, 6], ref[:, 7])
        xi1, xi2, reset_rows = self._batch_compensator(t, len(states), ref[:, 9], ref[:, 10], ref[:, 8])
        guards = {"xi1_reset": reset_rows}
        if g.form == "car":
            x, y, theta = states[:, 0], states[:, 1], states[:, 2]
            phi_c, guards["steering_singularity"] = clamp_steerings(states[:, 3])
            c, sn = np.cos(theta), np.sin(theta)
            tp = np.tan(phi_c)
            cp2 = libm_pow(np.cos(phi_c), 2)
            r1 = self._batch_r(zd1, (x, xi1 * c, -xi1 * xi1 * tp * sn / ell + xi2 * c))      # (52), (43)
            r2 = self._batch_r(zd2, (y, xi1 * sn, xi1 * xi1 * tp * c / ell + xi2 * sn))
            v1 = xi1                                                                       # (51)
            v2 = (-3.0 * xi2 * cp2 * tp / xi1 - ell * r1 * cp2 * sn / (xi1 * xi1)
                  + ell * r2 * cp2 * c / (xi1 * xi1))
            rate = xi1 * xi1 * xi1 * tp * tp / (ell * ell) + r1 * c + r2 * sn
        else:
            xc, theta_c, phi_c, guards["chained_singularity"], guards["steering_singularity"] = \
                guarded_chained_states(states, ell, g.chained_margin)
            r1 = self._batch_r(zd1, (xc[0], xi1, xi2))                                     # (44), (43)
            r2 = self._batch_r(zd2, (xc[3], xc[2] * xi1, xc[1] * xi1 * xi1 + xc[2] * xi2))
            u2 = (r2 - xc[2] * r1 - 3.0 * xc[1] * xi1 * xi2) / (xi1 * xi1)                  # (42)
            rate = r1
            v1, v2 = chained_inputs_to_cars(xi1, u2, theta_c, phi_c, ell)                  # (9)
        st = self._batch
        st["rate"] = rate
        bad = ~(np.isfinite(xi1) & np.isfinite(xi2) & np.isfinite(rate))
        if bad.any():   # never carry a non-finite compensator state into the next call
            st["none"] = st["none"] | bad
            v1, v2 = np.where(bad, 0.0, v1), np.where(bad, 0.0, v2)
        guards["compensator_non_finite"] = bad
        return v1, v2, guards

    def _batch_r(self, zd: tuple[np.ndarray, ...], z: tuple[np.ndarray, ...]) -> np.ndarray:
        """(43) elementwise, as :meth:`_r`."""
        g = self.gains
        return zd[3] + g.k_a * (zd[2] - z[2]) + g.k_v * (zd[1] - z[1]) + g.k_p * (zd[0] - z[0])

    def _batch_compensator(self, t: float, n: int, speed: np.ndarray, accel: np.ndarray, direction: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_advance` then :meth:`_threshold` per run: (xi1, xi2, rows whose xi1 was reset)."""
        g = self.gains
        st = getattr(self, "_batch", None)
        if st is None or len(st["none"]) != n:
            st = self._batch = {"xi1": np.zeros(n), "xi2": np.zeros(n), "rate": np.zeros(n),
                                "t_prev": np.zeros(n), "none": np.ones(n, dtype=bool)}
        init = st["none"] | (t < st["t_prev"])
        move = ~init & (t > st["t_prev"])
        xi1, xi2, rate = st["xi1"], st["xi2"], st["rate"]
        if move.any():   # advance_integrator_chain for two states, same operation order
            dt = t - st["t_prev"]
            a1 = ((0.0 + xi1 * 1.0) + xi2 * dt) + rate * (dt * (dt / 2))
            a2 = (0.0 + xi2 * 1.0) + rate * dt
            xi1, xi2 = (a1, a2) if move.all() else (np.where(move, a1, xi1), np.where(move, a2, xi2))
        if init.any():
            if g.xi_init == "xi0":
                xi1 = np.where(init, float(g.xi0[0]), xi1)
                xi2 = np.where(init, float(g.xi0[1]), xi2)
            else:
                xi1, xi2 = np.where(init, speed, xi1), np.where(init, accel, xi2)
            st["none"] = np.zeros(n, dtype=bool)
        thr = g.xi1_threshold
        small = np.abs(xi1) < thr
        if small.any():
            sign = np.where(xi1 != 0.0, np.where(xi1 > 0, 1.0, -1.0), np.where(direction >= 0, 1.0, -1.0))
            reset_to = sign * thr
            if g.xi1_reset == "reference":
                reset_to = np.where(np.abs(speed) >= thr, speed, reset_to)
            xi1 = np.where(small, reset_to, xi1)
        st["t_prev"] = np.full(n, t)
        st["xi1"], st["xi2"] = xi1, xi2
        return xi1, xi2, small

    def batch_reset(self, rows: np.ndarray) -> None:
        """:meth:`reset` for the runs of boolean mask ``rows`` (their compensator starts afresh)."""
        st = getattr(self, "_batch", None)
        if st is not None:
            st["none"] = st["none"] | rows
            st["rate"] = np.where(rows, 0.0, st["rate"])
            st["t_prev"] = np.where(rows, 0.0, st["t_prev"])


STRATEGY = DynamicFeedbackLinearization
