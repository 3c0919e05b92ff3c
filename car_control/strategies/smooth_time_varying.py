"""Smooth time-varying feedback: Sect. 4.1, skew-symmetric chained form (60)-(64), (67), (70)-(73).

Chained state reordered as chi = (x1, x4, x3, x2) (54); for the car (n = 4) the skew-symmetric
coordinates (60) are z1 = chi1, z2 = chi2, z3 = chi3, z4 = k1 chi2 + chi4, and the law (73)::

    u2 = -k1 k_w2 |u1| chi2 - (k1 + k2) u1 chi3 - k_w2 |u1| chi4

(w2 = -k_w2 |u1| z4, (63) with (66)). Proposition 2: for any u1 with |u1|, |u1'| bounded, the
function V = 1/2 (z2^2 + z3^2/k1 + z4^2/(k1 k2)) has V' = -k_w2 |u1| z4^2/(k1 k2) <= 0 (64); it is
reported in the diagnostics as ``lyapunov``. Defaults k1 = alpha^2/3, k2 = 8 alpha^2/3, k_w2 = 3 alpha
with alpha = 1 (the chapter's 1/3, 8/3, 3: three eigenvalues at -1 of the input-scaled linearisation).

Option ``task``:

- ``point`` (Proposition 3, reference: a :class:`~car_control.reference.types.Goal`): u1 = -k_u1 z1 +
  eta(Z2, t) (67) with the heat function ``heat``: eta1 = |Z2|^2 sin t (70);
  eta2 = sum_j a_j sin(beta_j t) z_{2+j} (71); eta3 = sum_j a_j tanh(b_j z_{2+j}/2) sin(beta_j t) (72)
  (tanh(b z/2) = (e^{bz} - 1)/(e^{bz} + 1)); eta4 = k_eta sin t while z2^2 + z3^2 + z4^2 >= epsilon,
  else 0. Chapter values: Figs. 20-26 eta2, k_u1 = 10, a = (40, 20, 20), beta = (1, 2, 3);
  Figs. 27-33 eta4, epsilon = 1e-3, k_eta = 20, k_u1 = 5. The state is expressed in the goal's frame
  (:func:`car_common.frames.to_frame`) and put in the chained form (8); inputs back through (9).
- ``path`` (Proposition 2, reference: a :class:`~car_control.reference.path.SampledPath`): the same u2 on the
  path chained form (15), with u1(t) = path_speed + path_speed_amplitude sin(path_speed_frequency t)
  given (it may change sign); inputs back through the (15) input transformation.

Singularities: the chained form (8) needs |theta| < pi/2 in the goal frame. When |cos theta| is
below ``cos_margin`` the cosine is clamped to +-cos_margin (guard ``chained_singularity``). For
|theta| > pi/2 the chart around theta = pi is used (x3 = tan theta vanishes there too): the car then
parks facing backwards. In path mode 1 - d c and cos(theta_p) are clamped (see
:mod:`car_control.reference.path_coordinates`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from car_common.frames import to_frame
from car_control.reference.batch_path_sequence import (
    BatchPathSequenceTracker,
    batch_path_chained,
    batch_path_chained_inputs,
)
from car_control.reference.kinds import ReferenceKind
from car_control.reference.path_coordinates import PathTracker, path_chained, path_chained_inputs
from car_control.reference.types import Goal
from car_control.strategies.base import State, Strategy, StrategyOutput, choice, gain


def goal_chained_state(state: State, goal: Goal, wheelbase: float, cos_margin: float
                       ) -> tuple[tuple[float, float, float, float], float, str]:
    """Chained coordinates (8) of ``state`` in the goal's frame, the cosine used, and the guard.

    Returns ((x1, x2, x3, x4), cos_theta_used, guard); the guard is ``chained_singularity`` when
    |cos theta| < cos_margin and the cosine was clamped to +-cos_margin.
    """
    x, y, theta = to_frame(state[0], state[1], state[2], goal.x, goal.y, goal.theta)
    phi = state[3]
    c = math.cos(theta)
    guard = ""
    if abs(c) < cos_margin:
        c = math.copysign(cos_margin, c) if c != 0.0 else cos_margin
        guard = "chained_singularity"
    sth = math.sin(theta)
    return (x, math.tan(phi) / (wheelbase * c * c * c), sth / c, y), c, guard


def chained_to_car(u1: float, u2: float, cos_theta: float, sin_theta: float, phi: float, wheelbase: float
                   ) -> tuple[float, float]:
    """Eq. (9) with a given (possibly clamped) cos(theta)."""
    sp, cp = math.sin(phi), math.cos(phi)
    c = cos_theta
    v1 = u1 / c
    v2 = -3.0 * sin_theta * sp * sp * u1 / (wheelbase * c * c) + wheelbase * c * c * c * cp * cp * u2
    return v1, v2


@dataclass(frozen=True)
class SmoothTimeVaryingGains:
    task: str = choice("point", ("point", "path"), "point: Proposition 3 (goal); path: Proposition 2 (path, u1 given)")
    heat: str = choice("eta2", ("eta1", "eta2", "eta3", "eta4"), "heat function eta of (67): (70), (71), (72), eta4")
    k1: float = gain(1.0 / 3.0, "k1 of (60)/(73) (alpha^2/3)", minimum=0.0, exclusive_minimum=True)
    k2: float = gain(8.0 / 3.0, "k2 of (61)/(73) (8 alpha^2/3)", minimum=0.0, exclusive_minimum=True)
    k_w2: float = gain(3.0, "k_w2 of (66)/(73) (3 alpha)", minimum=0.0, exclusive_minimum=True)
    k_u1: float = gain(10.0, "k_u1 of (67), 1/s", minimum=0.0, exclusive_minimum=True)
    a: tuple = gain((40.0, 20.0, 20.0), "a_j of eta2 (71) / eta3 (72)", length=3, nonzero=True)
    beta: tuple = gain((1.0, 2.0, 3.0), "beta_j of eta2 / eta3, rad/s (distinct)", length=3, nonzero=True)
    b: tuple = gain((1.0, 1.0, 1.0), "b_j of eta3 (72)", length=3, nonzero=True)
    k_eta: float = gain(20.0, "amplitude of eta4, m/s", minimum=0.0, exclusive_minimum=True)
    epsilon: float = gain(1e-3, "eta4 switches off when z2^2 + z3^2 + z4^2 < epsilon",
                          minimum=0.0, exclusive_minimum=True)
    path_speed: float = gain(1.0, "path task: mean of u1 = ds/dt, m/s")
    path_speed_amplitude: float = gain(0.0, "path task: amplitude of the sinusoidal part of u1, m/s", minimum=0.0)
    path_speed_frequency: float = gain(1.0, "path task: angular frequency of the sinusoidal part of u1, rad/s",
                                       minimum=0.0)
    cos_margin: float = gain(0.05, "smallest |cos theta| (goal frame) / |cos theta_p|, |1 - d c| used (guard)",
                             minimum=0.0, maximum=0.5, exclusive_minimum=True)


class SmoothTimeVarying(Strategy):
    """Samson's smooth time-varying feedback (Propositions 2 and 3, (73) and (67))."""

    name = "smooth_time_varying"
    Gains = SmoothTimeVaryingGains

    def __init__(self, wheelbase: float, gains: Any = None, trailers: Sequence[float] = ()):
        super().__init__(wheelbase, gains, trailers)
        if len(set(self.gains.beta)) != 3:
            raise ValueError(f"{self.name}.beta must be 3 distinct nonzero numbers, got {self.gains.beta!r}")

    @property
    def reference_kind(self) -> ReferenceKind:
        return ReferenceKind.PATH if self.gains.task == "path" else ReferenceKind.GOAL

    def reset(self) -> None:
        self._tracker = PathTracker()

    # --------------------------------------------------------------- pieces of the law
    def skew_coordinates(self, chi2: float, chi3: float, chi4: float) -> tuple[float, float, float]:
        """(z2, z3, z4) of (60) for n = 4."""
        return chi2, chi3, self.gains.k1 * chi2 + chi4

    def lyapunov(self, z2: float, z3: float, z4: float) -> float:
        """V of Proposition 2: 1/2 (z2^2 + z3^2/k1 + z4^2/(k1 k2))."""
        k1, k2 = self.gains.k1, self.gains.k2
        return 0.5 * (z2 * z2 + z3 * z3 / k1 + z4 * z4 / (k1 * k2))

    def steering_input(self, u1: float, chi2: float, chi3: float, chi4: float) -> float:
        """(73): u2 = -k1 k_w2 |u1| chi2 - (k1 + k2) u1 chi3 - k_w2 |u1| chi4."""
        g = self.gains
        return -g.k1 * g.k_w2 * abs(u1) * chi2 - (g.k1 + g.k2) * u1 * chi3 - g.k_w2 * abs(u1) * chi4

    def heat(self, t: float, z2: float, z3: float, z4: float) -> float:
        """eta(Z2, t) of (67): eta1 (70), eta2 (71), eta3 (72) or eta4."""
        g = self.gains
        z = (z2, z3, z4)
        if g.heat == "eta1":
            return (z2 * z2 + z3 * z3 + z4 * z4) * math.sin(t)
        if g.heat == "eta2":
            return sum(a * math.sin(bt * t) * zj for a, bt, zj in zip(g.a, g.beta, z))
        if g.heat == "eta3":
            return sum(a * math.tanh(0.5 * b * zj) * math.sin(bt * t) for a, b, bt, zj in zip(g.a, g.b, g.beta, z))
        return g.k_eta * math.sin(t) if z2 * z2 + z3 * z3 + z4 * z4 >= g.epsilon else 0.0

    # --------------------------------------------------------------- command
    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        if self.gains.task == "path":
            return self._path_command(t, state, reference)
        return self._point_command(t, state, reference)

    def _point_command(self, t: float, state: State, goal: Any) -> StrategyOutput:
        g = self.gains
        if not isinstance(goal, Goal):
            raise TypeError(f"{self.name} (task point) needs a Goal reference, got {type(goal).__name__}")
        (x1, x2, x3, x4), cos_theta, guard = goal_chained_state(state, goal, self.wheelbase, g.cos_margin)
        chi2, chi3, chi4 = x4, x3, x2
        z2, z3, z4 = self.skew_coordinates(chi2, chi3, chi4)
        eta = self.heat(t, z2, z3, z4)
        u1 = -g.k_u1 * x1 + eta
        u2 = self.steering_input(u1, chi2, chi3, chi4)
        theta = to_frame(state[0], state[1], state[2], goal.x, goal.y, goal.theta)[2]
        v1, v2 = chained_to_car(u1, u2, cos_theta, math.sin(theta), state[3], self.wheelbase)
        diagnostics: dict[str, float | str] = {
            "z1": x1, "z2": z2, "z3": z3, "z4": z4, "eta": eta, "u1": u1, "u2": u2,
            "lyapunov": self.lyapunov(z2, z3, z4), "heat": g.heat,
        }
        return StrategyOutput(v1, v2, diagnostics, guard=guard)

    def path_speed(self, t: float) -> float:
        """u1(t) of the path task."""
        g = self.gains
        return g.path_speed + g.path_speed_amplitude * math.sin(g.path_speed_frequency * t)

    def _path_command(self, t: float, state: State, path: Any) -> StrategyOutput:
        g = self.gains
        u1 = self.path_speed(t)
        pc = self._tracker.coordinates(state, path, 1.0 if u1 >= 0 else -1.0)
        ch = path_chained(pc.s, pc.d, pc.theta_p, pc.phi, pc.c, pc.dc, pc.ddc, self.wheelbase, g.cos_margin)
        chi2, chi3, chi4 = ch.x4, ch.x3, ch.x2
        z2, z3, z4 = self.skew_coordinates(chi2, chi3, chi4)
        u2 = self.steering_input(u1, chi2, chi3, chi4)
        v1, v2, guard = path_chained_inputs(u1, u2, pc.d, pc.theta_p, pc.phi, pc.c, pc.dc, pc.ddc,
                                            self.wheelbase, g.cos_margin)
        diagnostics: dict[str, float | str] = {
            "s": pc.s, "d": pc.d, "theta_p": pc.theta_p, "z2": z2, "z3": z3, "z4": z4, "u1": u1, "u2": u2,
            "lyapunov": self.lyapunov(z2, z3, z4), "segment": float(self._tracker.segment),
        }
        return StrategyOutput(v1, v2, diagnostics, guard=guard)

    # --------------------------------------------------------------- batch (numpy, N runs)
    def batch_command(self, t: float, states: np.ndarray, references: Any
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """:meth:`command` for N runs at once (numpy, same formulas and operation order; no diagnostics).

        ``states`` is ``[N, 4]``, ``references`` one Goal (task point) or one path (task path) per
        run. Task path keeps a projection hint and segment per run (:meth:`batch_reset`); task point
        has no state. Returns ``(v1, v2, guards)`` before the input guard.
        """
        if self.gains.task == "path":
            return self._batch_path(t, states, references)
        return self._batch_point(t, states, references)

    def batch_tracker(self) -> BatchPathSequenceTracker:
        """The per-run path trackers of the batch law in task path (created on first use)."""
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is None:
            tracker = self._batch_tracker = BatchPathSequenceTracker()
        return tracker

    def batch_reset(self, rows: np.ndarray) -> None:
        """:meth:`reset` for the runs of boolean mask ``rows``."""
        tracker = getattr(self, "_batch_tracker", None)
        if tracker is not None:
            tracker.reset(rows)

    def _batch_steering_input(self, u1: Any, chi2: np.ndarray, chi3: np.ndarray, chi4: np.ndarray) -> np.ndarray:
        """(73) elementwise (:meth:`steering_input`)."""
        g = self.gains
        au1 = np.abs(u1)
        return -g.k1 * g.k_w2 * au1 * chi2 - (g.k1 + g.k2) * u1 * chi3 - g.k_w2 * au1 * chi4

    def _batch_heat(self, t: float, z2: np.ndarray, z3: np.ndarray, z4: np.ndarray) -> np.ndarray:
        """:meth:`heat` elementwise: eta1 (70), eta2 (71), eta3 (72) or eta4."""
        g = self.gains
        z = (z2, z3, z4)
        if g.heat == "eta1":
            return (z2 * z2 + z3 * z3 + z4 * z4) * math.sin(t)
        if g.heat == "eta2":
            total = np.zeros_like(z2)
            for a, bt, zj in zip(g.a, g.beta, z):
                total = total + a * math.sin(bt * t) * zj
            return total
        if g.heat == "eta3":
            total = np.zeros_like(z2)
            for a, b, bt, zj in zip(g.a, g.b, g.beta, z):
                total = total + a * np.tanh(0.5 * b * zj) * math.sin(bt * t)
            return total
        return np.where(z2 * z2 + z3 * z3 + z4 * z4 >= g.epsilon, g.k_eta * math.sin(t), 0.0)

    def _batch_goals(self, references: Any) -> tuple[np.ndarray, ...]:
        """Per run: goal x, y, theta and cos, sin of its heading (math, once per distinct goal)."""
        cached = getattr(self, "_batch_goal_cache", None)
        if cached is None or cached[0] is not references:
            rows: dict[int, tuple[float, ...]] = {}
            table = []
            for goal in references:
                if not isinstance(goal, Goal):
                    raise TypeError(f"{self.name} (task point) needs a Goal reference, got {type(goal).__name__}")
                if id(goal) not in rows:
                    rows[id(goal)] = (goal.x, goal.y, goal.theta, math.cos(goal.theta), math.sin(goal.theta))
                table.append(rows[id(goal)])
            cached = self._batch_goal_cache = (references, tuple(np.array(col) for col in zip(*table)))
        return cached[1]

    def _batch_point(self, t: float, states: np.ndarray, references: Any
                     ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        g = self.gains
        wheelbase = self.wheelbase
        gx, gy, gth, gc, gs = self._batch_goals(references)
        # to_frame, then goal_chained_state (8)
        dx, dy = states[:, 0] - gx, states[:, 1] - gy
        x1, y = gc * dx + gs * dy, -gs * dx + gc * dy
        theta = np.mod(states[:, 2] - gth + math.pi, 2.0 * math.pi) - math.pi   # wrap_angle
        phi = states[:, 3]
        c = np.cos(theta)
        clamped = np.abs(c) < g.cos_margin
        c = np.where(clamped, np.where(c != 0.0, np.copysign(g.cos_margin, c), g.cos_margin), c)
        x2, x3, x4 = np.tan(phi) / (wheelbase * c * c * c), np.sin(theta) / c, y
        chi2, chi3, chi4 = x4, x3, x2
        z2, z3, z4 = chi2, chi3, g.k1 * chi2 + chi4                                         # (60)
        u1 = -g.k_u1 * x1 + self._batch_heat(t, z2, z3, z4)                                  # (67)
        u2 = self._batch_steering_input(u1, chi2, chi3, chi4)                               # (73)
        # chained_to_car (9)
        sp, cp = np.sin(phi), np.cos(phi)
        v1 = u1 / c
        v2 = -3.0 * np.sin(theta) * sp * sp * u1 / (wheelbase * c * c) + wheelbase * c * c * c * cp * cp * u2
        return v1, v2, ({"chained_singularity": clamped} if clamped.any() else {})

    def _batch_path(self, t: float, states: np.ndarray, references: Any
                    ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        g = self.gains
        u1 = self.path_speed(t)
        tracker = self.batch_tracker()
        _s, d, theta_p, phi, c, dc, ddc = tracker.coordinates(states, references, 1.0 if u1 >= 0 else -1.0)
        ch = batch_path_chained(d, theta_p, phi, c, dc, self.wheelbase, g.cos_margin)
        chi2, chi3, chi4 = ch.x4, ch.x3, ch.x2
        u2 = self._batch_steering_input(u1, chi2, chi3, chi4)                               # (73)
        v1, v2 = batch_path_chained_inputs(ch, u1, u2, d, phi, c, dc, ddc, self.wheelbase)
        guards = {"curvature_centre": ch.curvature_centre, "perpendicular": ch.perpendicular}
        return v1, v2, {k: v for k, v in guards.items() if v.any()}


STRATEGY = SmoothTimeVarying
