"""Path following by input scaling: Sect. 4.1.1, eqs. (58)-(59) on the path chained form (15).

Reordered chained state chi = (x1, x4, x3, x2) = (s, d, (1 - d c) tan theta_p, x2). With u1 given
(the desired speed of the projection along the path, ds/dt in m/s; negative = backwards along the
path) the law (59) for the car is::

    u2 = -k1 |u1| chi2 - k2 u1 chi3 - k3 |u1| chi4

which places the poles of the arc-length dynamics (57) at the roots of s^3 + k3 s^2 + k2 s + k1.
Defaults k1 = alpha^3, k2 = 3 alpha^2, k3 = 3 alpha with alpha = 1 (three poles at -1 per metre of
path, the input-scaled (30) gains and the chapter's choice of eigenvalues in Sect. 4.1.4).
The car inputs follow from (15): v1 = (1 - d c)/cos(theta_p) u1, v2 = alpha2 (u2 - alpha1 u1).

Singularities: 1 - d c = 0 (car at the centre of curvature) and cos(theta_p) = 0 (perpendicular to
the path). Both are clamped to ``min_margin`` in the transformation and reported as the guard
(``curvature_centre`` / ``perpendicular``). When |cos theta_p| falls below ``reorient_margin`` the
law no longer trusts the chained form: it keeps v1 and steers towards phi = 0 (guard ``perpendicular``).
A path with cusps (:class:`car_control.reference.path.PathSequence`) is followed segment by segment; after a
cusp theta_p is near pi and the same u1 > 0 drives the car backwards (see :mod:`car_control.reference.path`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from car_control.reference.batch_path_sequence import (
    BatchPathSequenceTracker,
    batch_path_chained,
    batch_path_chained_inputs,
)
from car_control.reference.kinds import ReferenceKind
from car_control.reference.path_coordinates import PathTracker, path_chained, path_chained_inputs
from car_control.strategies.base import State, Strategy, StrategyOutput, gain


@dataclass(frozen=True)
class InputScalingGains:
    path_speed: float = gain(1.0,
                             "u1: desired speed of the projection along the path, m/s (negative: backwards along it)")
    k1: float = gain(1.0, "gain on chi2 = d, 1/m^2 (alpha^3 with alpha = 1)", minimum=0.0, exclusive_minimum=True)
    k2: float = gain(3.0, "gain on chi3 = (1 - d c) tan(theta_p), 1/m (3 alpha^2)", minimum=0.0, exclusive_minimum=True)
    k3: float = gain(3.0, "gain on chi4 = x2, 1/m (3 alpha)", minimum=0.0, exclusive_minimum=True)
    min_margin: float = gain(1e-3, "smallest |1 - d c| and |cos theta_p| in the transformation (guard)",
                             minimum=0.0, maximum=0.5, exclusive_minimum=True)
    reorient_margin: float = gain(0.05, "below this |cos theta_p| the chained form is not trusted",
                                  minimum=0.0, maximum=0.9)
    steering_recovery_gain: float = gain(2.0, "phi' = -gain phi while not trusting the chained form, 1/s", minimum=0.0)


class InputScalingPathFollowing(Strategy):
    """(58)-(59): u2 = u1 * ubar2(chi) on the path chained form, u1 = path_speed."""

    name = "input_scaling_path_following"
    Gains = InputScalingGains
    _reference_kind = ReferenceKind.PATH

    def reset(self) -> None:
        self._tracker = PathTracker()

    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        g = self.gains
        u1 = g.path_speed
        pc = self._tracker.coordinates(state, reference, 1.0 if u1 >= 0 else -1.0)
        ch = path_chained(pc.s, pc.d, pc.theta_p, pc.phi, pc.c, pc.dc, pc.ddc, self.wheelbase, g.min_margin)
        chi2, chi3, chi4 = ch.x4, ch.x3, ch.x2
        u2 = -g.k1 * abs(u1) * chi2 - g.k2 * u1 * chi3 - g.k3 * abs(u1) * chi4
        v1, v2, guard = path_chained_inputs(u1, u2, pc.d, pc.theta_p, pc.phi, pc.c, pc.dc, pc.ddc,
                                            self.wheelbase, g.min_margin)
        if abs(math.cos(pc.theta_p)) < g.reorient_margin:
            v1 = u1 * math.copysign(1.0, math.cos(pc.theta_p))
            v2 = -g.steering_recovery_gain * pc.phi
            guard = "perpendicular"
        diagnostics: dict[str, float | str] = {
            "s": pc.s, "d": pc.d, "theta_p": pc.theta_p, "curvature": pc.c, "dcurvature": pc.dc,
            "chi2": chi2, "chi3": chi3, "chi4": chi4, "u1": u1, "u2": u2,
            "segment": float(self._tracker.segment), "error_norm": math.sqrt(chi2 * chi2 + chi3 * chi3 + chi4 * chi4),
        }
        return StrategyOutput(v1, v2, diagnostics, guard=guard)

    # --------------------------------------------------------------- batch (numpy, N runs)
    def batch_tracker(self) -> BatchPathSequenceTracker:
        """The per-run path trackers of the batch law (created on first use)."""
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is None:
            tracker = self._batch_tracker = BatchPathSequenceTracker()
        return tracker

    def batch_command(self, t: float, states: np.ndarray, references: Any
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """:meth:`command` for N runs at once (numpy, same formulas and operation order; no diagnostics).

        ``states`` is ``[N, 4]``, ``references`` one SampledPath or PathSequence per run; each run
        keeps its projection hint and segment as the scalar :class:`PathTracker` does
        (:meth:`batch_reset` forgets them). Returns ``(v1, v2, guards)`` before the input guard.
        """
        return self.batch_follow(states, references, self.gains.path_speed)

    def batch_follow(self, states: np.ndarray, references: Any, u1: Any
                     ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """(58)-(59) on (15) elementwise for the given u1 (a number or one per run, m/s)."""
        g = self.gains
        direction = np.where(np.asarray(u1) >= 0, 1.0, -1.0)
        _s, d, theta_p, phi, c, dc, ddc = self.batch_tracker().coordinates(states, references, direction)
        ch = batch_path_chained(d, theta_p, phi, c, dc, self.wheelbase, g.min_margin)
        chi2, chi3, chi4 = ch.x4, ch.x3, ch.x2
        au1 = np.abs(u1)
        u2 = -g.k1 * au1 * chi2 - g.k2 * u1 * chi3 - g.k3 * au1 * chi4                       # (59)
        v1, v2 = batch_path_chained_inputs(ch, u1, u2, d, phi, c, dc, ddc, self.wheelbase)
        bad_e, bad_c = ch.curvature_centre, ch.perpendicular
        cos_p = np.cos(theta_p)
        reorient = np.abs(cos_p) < g.reorient_margin
        if reorient.any():
            v1 = np.where(reorient, u1 * np.copysign(1.0, cos_p), v1)
            v2 = np.where(reorient, -g.steering_recovery_gain * phi, v2)
        guards = {"curvature_centre": bad_e & ~reorient, "perpendicular": bad_c | reorient}
        return v1, v2, {k: v for k, v in guards.items() if v.any()}

    def batch_reset(self, rows: np.ndarray) -> None:
        """:meth:`reset` for the runs of boolean mask ``rows`` (segment 0, next state searched afresh)."""
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is not None:
            tracker.reset(rows)


STRATEGY = InputScalingPathFollowing
