"""Trajectory tracking of the last trailer by dynamic feedback linearisation of the (2, n) chained
form, Proposition 1 / (50) with n = N + 4 (pure).

The car tows N on-axle trailers; the output is the last axle's midpoint ``p_N``, whose reference
trajectory ``p_d(t)`` comes with exact time derivatives up to order ``n - 1 = N + 3``
(:func:`car_control.reference.derivatives.output_derivatives`: curves line, circle, sinusoid, eight;
any other reference is refused with a ValueError). In an output frame (:class:`GoalFrame` at the
origin, turned to a heading alpha) the state has Sørdalen's chained coordinates ``z``
(:mod:`car_control.trailer_chained`), and Proposition 1 applies to them unchanged
(:class:`car_control.chained_general.ChainedOutputMap`): ``u1 = xi1``, n - 2 integrators
``xi_j' = xi_{j+1}``, ``xi_{n-2}' = u1_bar``, the output derivatives up to order n - 2 from (48), and
(50) ``u1_bar = r1``, ``u2 = (r2 - z_{n-1} r1 - g) / xi1^(n-2)`` with (43) generalised,
``r_i = z_di^(n-1) + sum_j k_j (z_di^(j) - z_i^(j))``, gains :func:`repeated_pole_gains` (all poles of
both (n-1)-th order chains at ``-pole``). The car's inputs from :func:`vehicle_inputs`.

Frame switch. Proposition 1 needs ``u1 = x_N' != 0`` and the chained form ``|theta_N - alpha| <
pi/2``; on a circle or the eight the last axle turns all the way round, so alpha is switched to the
current last-trailer heading whenever ``|theta_N - alpha| > frame_switch``. The compensator is
converted exactly: the output derivatives ``p_N^(k)`` (k = 1..n-2) in the old frame (``z1^(k) = xi_k``,
``zn^(k)`` from (48)) are rotated into the new frame, whose first components are the new
``xi_k``. Those describe the same motion (same v1 and derivatives), so the command at the switch is
unchanged, and the closed loop ``z^(n-1) = r`` with the same gains on both channels is invariant under
rotations: the switch leaves the tracking error dynamics alone (up to the zero-order hold of
``u1_bar`` over one control period, which is held in the frame it was computed in).

Compensator: initialised from the reference on the first call (``xi_k = z_d1^(k)``, exact
reproduction when the state is on the reference); advanced exactly between calls for the held
``u1_bar`` (:func:`advance_integrator_chain`); re-initialised by a call at an earlier time.
Guards (reported in ``guard``, the law's diagnostics say more): ``xi1_reset`` (``|xi1| <
xi1_threshold``: set to the threshold with its sign, as the car's law); ``chained_domain``
(a hitch angle or the steering within ``chained_margin`` of pi/2: a stop, diagnostic
``chained_problem`` names it); ``hitch_limit`` (:class:`car_control.strategies._hitch.HitchGuard`:
forward with the steering straightened until the hitches are back below the limit; the compensator
then restarts from the reference). After a ``chained_domain`` stop the compensator restarts from the reference too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

from car_common.frames import wrap_angle_atan2
from car_common.trailer_geometry import hitch_angles, last_axle
from car_control.chained_general import ChainedOutputMap, advance_integrator_chain, repeated_pole_gains, tracking_input
from car_control.reference.derivatives import output_derivatives
from car_control.reference.kinds import ReferenceKind
from car_control.reference.trailer_flat import trailer_reference
from car_control.strategies._hitch import HitchGuard, hitch_limit_gain
from car_control.strategies.base import Strategy, StrategyOutput, gain
from car_control.trailer_chained import (
    ChainedDomainError,
    GoalFrame,
    chained_order,
    chained_point,
    chained_problem,
    vehicle_inputs,
)


def _rotate_into(heading: float, xs: Sequence[float], ys: Sequence[float]) -> tuple[list[float], list[float]]:
    """Components of the vectors ``(xs[k], ys[k])`` along ``heading`` and to its left."""
    c, s = math.cos(heading), math.sin(heading)
    return [c * a + s * b for a, b in zip(xs, ys)], [c * b - s * a for a, b in zip(xs, ys)]


def _rotate_out(heading: float, along: Sequence[float], left: Sequence[float]) -> tuple[list[float], list[float]]:
    """The inverse of :func:`_rotate_into`."""
    c, s = math.cos(heading), math.sin(heading)
    return [c * a - s * b for a, b in zip(along, left)], [s * a + c * b for a, b in zip(along, left)]


@dataclass(frozen=True)
class Gains:
    pole: float = gain(2.0, "all poles of the two (n-1)-th order error chains at -pole, 1/s",
                       minimum=0.0, exclusive_minimum=True, unit="1/s")
    xi1_threshold: float = gain(0.05, "|xi1| (the last axle's speed along the frame heading) below which "
                                "xi1 is reset to it, m/s", minimum=0.0, exclusive_minimum=True, unit="m/s")
    frame_switch: float = gain(math.pi / 4, "|theta_N - frame heading| above which the output frame turns to "
                               "theta_N, rad", minimum=0.0, maximum=1.4, exclusive_minimum=True, unit="rad")
    chained_margin: float = gain(0.05, "smallest distance of |beta_i| and |phi| from pi/2 at which the law "
                                 "still runs (else a stop, guard chained_domain), rad",
                                 minimum=0.0, maximum=0.5, exclusive_minimum=True, unit="rad")
    hitch_limit: float = hitch_limit_gain()


class TrailerDynamicFeedbackLinearization(Strategy):
    """Proposition 1 on the N-trailer chained form with frame switching; output the last axle."""

    name = "trailer_dynamic_feedback_linearization"
    Gains = Gains
    _reference_kind = ReferenceKind.TRAJECTORY
    accepted_curves = ("line", "circle", "sinusoid", "eight")  # exact derivatives of any order
    steered_point = "last_trailer_axle"
    uses_trailers = True

    def reset(self) -> None:
        n = chained_order(self.trailer_lengths)
        self._n = n
        self._map = ChainedOutputMap(n)
        self._gains = repeated_pole_gains(n - 1, self.gains.pole)
        self._xi: list[float] | None = None
        self._rate = 0.0            # u1_bar held since the previous call
        self._t_prev = 0.0
        self._alpha = 0.0           # output frame heading, rad
        self.frame_switches = 0
        self._hitch = HitchGuard(self.gains.hitch_limit)

    @property
    def frame_heading(self) -> float:
        """The output frame's heading alpha (rad)."""
        return self._alpha

    @property
    def compensator_state(self) -> tuple[float, ...] | None:
        """(xi1..xi_{n-2}) in the current frame after the last call, or None before the first."""
        return None if self._xi is None else tuple(self._xi)

    # -- frame and compensator ----------------------------------------------------------------------
    def _frame(self) -> GoalFrame:
        return GoalFrame(0.0, 0.0, self._alpha)

    def switch_frame(self, state: Sequence[float], heading: float) -> None:
        """Turn the output frame to ``heading`` (rad), converting the compensator exactly: the last
        axle's derivatives of order 1..n-2 from (48) in the old frame, rotated into the new one."""
        if self._xi is None:
            self._alpha = heading
            return
        point = chained_point(state, self.wheelbase, self.trailer_lengths, self._frame())
        along, left = self._map.output_derivatives(point.z, self._xi)
        wx, wy = _rotate_out(self._alpha, along[1:], left[1:])
        new_along, _ = _rotate_into(heading, wx, wy)
        self._alpha = heading
        self._xi = new_along
        self.frame_switches += 1

    def _advance(self, t: float, state: Sequence[float], xs: Sequence[float], ys: Sequence[float]) -> None:
        if self._xi is None or t < self._t_prev:
            self._alpha = last_axle(state, self.trailer_lengths)[2]
            along, _ = _rotate_into(self._alpha, xs[1:self._n - 1], ys[1:self._n - 1])
            self._xi = along          # xi_k = z_d1^(k), k = 1..n-2
            self.frame_switches = 0
        elif t > self._t_prev:
            self._xi = advance_integrator_chain(self._xi, self._rate, t - self._t_prev)
        self._t_prev = t

    # -- the law ----------------------------------------------------------------------------------
    def command(self, t: float, state: Sequence[float], reference: Any) -> StrategyOutput:
        g = self.gains
        n, ell, lengths = self._n, self.wheelbase, self.trailer_lengths
        xs, ys, direction = output_derivatives(reference, t, n - 1)
        self._advance(t, state, xs, ys)
        guards: list[str] = []
        xn, yn, theta_n = last_axle(state, lengths)
        diagnostics: dict[str, float | str] = {"ex": xs[0] - xn, "ey": ys[0] - yn}
        for i, beta in enumerate(hitch_angles(state[2], state[4:]), start=1):
            diagnostics[f"beta_{i}"] = beta
        problem = chained_problem(state, ell, lengths, self._frame(), g.chained_margin)
        if problem == "last_heading" or abs(wrap_angle_atan2(theta_n - self._alpha)) > g.frame_switch:
            try:
                self.switch_frame(state, theta_n)
            except (ChainedDomainError, OverflowError, ZeroDivisionError, ValueError):
                # the old frame (or a runaway compensator) is unusable: start the compensator afresh
                self._xi = None
                self._advance(t, state, xs, ys)
            problem = chained_problem(state, ell, lengths, self._frame(), g.chained_margin)
        diagnostics.update({"frame_heading": self._alpha, "frame_switches": float(self.frame_switches)})
        if problem:
            self._rate = 0.0
            self._xi = None                       # re-initialised from the reference when the law resumes
            diagnostics["chained_problem"] = problem
            if problem.startswith("hitch_"):      # jackknifing: the recovery straightens the train
                v1, v2 = self._hitch.recover(state)
                return StrategyOutput(v1, v2, diagnostics, guard="chained_domain hitch_limit")
            return StrategyOutput(0.0, 0.0, diagnostics, guard="chained_domain")
        xi = self._xi
        if abs(xi[0]) < g.xi1_threshold:
            sign = (1.0 if xi[0] > 0 else -1.0) if xi[0] != 0.0 else (1.0 if direction >= 0 else -1.0)
            xi[0] = sign * g.xi1_threshold
            guards.append("xi1_reset")
        try:
            point = chained_point(state, ell, lengths, self._frame())
            z1, zn = self._map.output_derivatives(point.z, xi)                 # (48)
            d1, dn = _rotate_into(self._alpha, xs, ys)                         # the reference in the frame
            r1 = tracking_input(d1, z1, self._gains)                           # (43) generalised
            r2 = tracking_input(dn, zn, self._gains)
            u1, u2, self._rate = self._map.control(point.z, xi, r1, r2)        # (50)
            v1, v2 = vehicle_inputs(point, u1, u2)
        except (ChainedDomainError, OverflowError, ZeroDivisionError, ValueError) as exc:  # near a singularity
            self._rate = 0.0
            self._xi = None
            diagnostics["chained_problem"] = str(exc)
            return StrategyOutput(0.0, 0.0, diagnostics, guard=" ".join([*guards, "chained_domain"]))
        v1, v2, hitch = self._hitch.apply(state, ell, lengths, v1, v2)
        if hitch:                                 # recovering: the compensator restarts afterwards
            guards.append(hitch)
            self._xi, self._rate = None, 0.0
        diagnostics.update({"xi1": xi[0], "u1": u1, "u2": u2, "r1": r1, "r2": r2})
        try:
            ref = trailer_reference(xs, ys, direction, ell, lengths)
            diagnostics.update({"v_d1": ref.v1, "v_d2": ref.v2})
        except ValueError:
            pass
        if not all(math.isfinite(v) for v in (*xi, self._rate, v1, v2)):
            self._xi = None                       # never carry a non-finite compensator into the next call
            guards.append("compensator_non_finite")
            return StrategyOutput(0.0, 0.0, {k: v for k, v in diagnostics.items()
                                             if isinstance(v, str) or math.isfinite(v)}, guard=" ".join(guards))
        return StrategyOutput(v1, v2, diagnostics, guard=" ".join(guards))


STRATEGY = TrailerDynamicFeedbackLinearization
