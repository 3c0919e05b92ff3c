"""Linear time-varying MPC on the kinematic model, following a path (rear axle; OSQP, warm-started).

The baseline of the seed notes ("Path-tracking baselines", linear MPC after PythonRobotics'
``model_predictive_speed_and_steer_control``; Paden et al. 2016, Sect. V-C): every
``replan_period`` s the strategy solves the QP of :mod:`car_control.strategies._mpc_qp` -- eq. (4)
for the rear-axle midpoint, x' = v cos(theta), y' = v sin(theta), theta' = v tan(delta)/l,
discretised over ``horizon`` steps of ``step`` s and linearised about the reference (or about the
previous plan rolled out from the measured state) -- with the steering ANGLE delta as the decision,
|delta| <= ``max_steer`` and |delta_{k+1} - delta_k| <= ``max_steer_rate`` step (delta_{-1} the
angle commanded now, its change bounded by ``max_steer_rate`` times the time it has been held, so
re-solving more often than once a step keeps the commanded angle within the rate bound; on a first
solve delta_{-1} is the measured phi). The speed is NOT a decision: the car drives at the desired path speed
(v1 = ``path_speed``, its sign flipped when the car points against the path, see below).

Reference along the horizon: from the projection s_0 of the rear axle on the path,
s_k = s_0 + path_speed k step, r_k = (x(s_k), y(s_k), theta_t(s_k)), and the curvature feedforward
delta_ref_k = atan(l c(s_k)). The errors are weighted in the reference's tangent frame
(``q_longitudinal``, ``q_lateral``, ``q_heading``; PythonRobotics' Q = diag(1, 1, 0.5, 0.5) on
(x, y, v, yaw) without the speed), the input by ``r_steer`` on delta - delta_ref and ``r_steer_rate``
on its increments (PythonRobotics' R = 0.01, R_d = 1 on steering).

Between solves the planned delta_k is held over its step (the model's zero-order hold); the car's
steering rate is v2 = k_phi (delta - phi) (:mod:`car_control.strategies._steering`). A failed solve
(OSQP status other than solved, or a non-finite solution) keeps the previous plan, or without one
the feedforward delta = atan(l c), reported as guard ``mpc_fallback_previous_plan`` /
``mpc_fallback_feedforward``; the next solve is tried one ``replan_period`` later.
``reset()`` drops the plan and the solver (the next solve is cold).

Reverse driving: the projection moves along the path at ds/dt = ``path_speed`` (negative: towards
decreasing s). The car's orientation o = sign(cos(theta_p)) is taken when it enters a segment: o = 1
when it points along the path's tangent, -1 against it. Then v1 = o path_speed (the car reverses when
v1 < 0), the reference heading is theta_t + pi when o = -1, and the feedforward is
delta_ref = atan(o l c) (from theta_t' = c ds/dt = v1 tan(delta)/l). On a path with cusps
(:class:`car_control.reference.path.PathSequence`, see :mod:`car_control.reference.path`) the
orientation is taken again on each segment, so a Reeds-Shepp path is followed forwards and backwards.

Diagnostics (``/diagnostics`` and the headless ``diagnostics.csv``): ``solve_time_ms`` (wall time
of the last solve, data building included), ``solve_time_max_ms`` (since reset), ``solves``,
``solve_iterations``, ``osqp_status`` (text), ``replanned`` (1 on a command that solved), the
path coordinates and the commanded ``delta``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from car_common.frames import wrap_angle
from car_control.reference.kinds import ReferenceKind
from car_control.reference.path import PathSequence, SampledPath
from car_control.reference.path_coordinates import PathTracker
from car_control.strategies._batch_mpc import BatchMpc
from car_control.strategies._mpc_qp import QpSolution, QpWeights, SteeringQp, rollout
from car_control.strategies._steering import SERVO_GAIN, SERVO_GAIN_DOC, clip, steering_rate_to
from car_control.strategies.base import State, Strategy, StrategyOutput, choice, gain

#: Small time tolerance of the replanning clock, s.
_EPS_T = 1e-9


@dataclass(frozen=True)
class MpcGains:
    path_speed: float = gain(1.0, "desired speed along the path, m/s (the drive speed; negative: backwards along it)",
                             nonzero=True, minimum=-10.0, maximum=10.0, unit="m/s")
    horizon: int = gain(5, "prediction horizon N, steps", integer=True, minimum=1, maximum=50)
    step: float = gain(0.2, "MPC step dt of the discretised model, s", minimum=0.0, maximum=2.0,
                       exclusive_minimum=True, unit="s")
    replan_period: float = gain(0.05, "time between solves, s (0: every control period; the plan is held between)",
                                minimum=0.0, maximum=2.0, unit="s")
    q_longitudinal: float = gain(1.0, "weight of the along-path position error, 1/m^2", minimum=0.0)
    q_lateral: float = gain(1.0, "weight of the lateral position error, 1/m^2", minimum=0.0)
    q_heading: float = gain(0.5, "weight of the heading error, 1/rad^2", minimum=0.0)
    r_steer: float = gain(0.01, "weight of (delta - atan(l c))^2, the deviation from the feedforward, 1/rad^2",
                          minimum=0.0, exclusive_minimum=True)
    r_steer_rate: float = gain(1.0, "weight of (delta_k - delta_{k-1})^2, 1/rad^2", minimum=0.0)
    max_steer: float = gain(math.radians(45.0), "|delta| bound, rad (45 deg)", minimum=0.0, maximum=1.5,
                            exclusive_minimum=True, unit="rad")
    max_steer_rate: float = gain(math.radians(30.0), "|delta'| bound over the horizon, rad/s (30 deg/s)",
                                 minimum=0.0, exclusive_minimum=True, unit="rad/s")
    linearization: str = choice("reference", ["reference", "previous"],
                                "linearise about the reference, or about the previous plan rolled out from the state")
    servo_gain: float = gain(SERVO_GAIN, SERVO_GAIN_DOC, minimum=0.0, exclusive_minimum=True, unit="1/s")


class Mpc(Strategy):
    """Linear time-varying MPC (OSQP) of the steering angle on the kinematic model, speed fixed."""

    name = "mpc"
    Gains = MpcGains
    _reference_kind = ReferenceKind.PATH
    steered_point = "rear_axle"

    def reset(self) -> None:
        g = self.gains
        self._tracker = PathTracker()
        self._qp = SteeringQp(QpWeights(g.horizon, g.step, g.q_longitudinal, g.q_lateral, g.q_heading, g.r_steer,
                                        g.r_steer_rate, g.max_steer, g.max_steer_rate), self.wheelbase)
        self._plan: np.ndarray | None = None  # delta_0 .. delta_{N-1}, rad, from t_plan
        self._t_plan = 0.0
        self._t_attempt: float | None = None
        self._fallback = ""
        self._last: QpSolution | None = None
        self._solves = 0
        self._max_ms = 0.0
        self._orientation = 1.0  # o: +1 the car points along the path's tangent, -1 against it
        self._orientation_key: tuple[int, int] | None = None  # (id of the path, segment) o was taken on
        self._plan_key: tuple[int, int] | None = None

    # ------------------------------------------------------------------ helpers
    def _segment(self, reference: Any) -> SampledPath:
        if isinstance(reference, PathSequence):
            return reference.segments[self._tracker.segment]
        return reference

    def _index(self, t: float) -> int:
        """The step of the plan that holds at time ``t`` (the last one beyond the horizon)."""
        j = int(math.floor((t - self._t_plan) / self.gains.step + _EPS_T))
        return min(max(j, 0), self.gains.horizon - 1)

    def _planned(self, t: float) -> float:
        """The plan's delta at time ``t`` (held over each step)."""
        assert self._plan is not None
        return float(self._plan[self._index(t)])

    def _reference(self, path: SampledPath, s0: float) -> tuple[np.ndarray, np.ndarray]:
        """r_0 .. r_N (N+1, 3) and delta_ref_0 .. delta_ref_{N-1} along the horizon."""
        g, n = self.gains, self.gains.horizon
        refs = np.empty((n + 1, 3))
        deltas = np.empty(n + 1)
        flip = 0.0 if self._orientation > 0 else math.pi
        for k in range(n + 1):
            x, y, th, c, _, _ = path.evaluate(s0 + g.path_speed * k * g.step)
            refs[k] = (x, y, th + flip)
            deltas[k] = clip(math.atan(self.wheelbase * c * self._orientation), g.max_steer)
        refs[:, 2] = np.unwrap(refs[:, 2])
        return refs, deltas[:n]

    def _solve(self, t: float, z0: np.ndarray, phi: float, refs: np.ndarray, ref_deltas: np.ndarray,
               speed: float) -> None:
        g, n = self.gains, self.gains.horizon
        if g.linearization == "previous" and self._plan is not None:
            bar_deltas = np.array([self._planned(t + k * g.step) for k in range(n)])
        else:
            bar_deltas = ref_deltas.copy()
        if g.linearization == "previous":
            bar_states = rollout(z0, bar_deltas, speed * g.step, self.wheelbase)[:n]
        else:
            bar_states = refs[:n]
        if self._plan is None:
            delta_prev, tau = phi, g.step
        else:  # the angle commanded now, held since the start of its step
            delta_prev, tau = self._planned(t), t - (self._t_plan + self._index(t) * g.step)
        sol = self._qp.solve(z0, delta_prev, tau, speed, refs, ref_deltas, bar_states, bar_deltas)
        self._last = sol
        self._solves += 1
        self._max_ms = max(self._max_ms, sol.solve_time_ms)
        self._t_attempt = t
        if sol.ok:
            self._plan, self._t_plan, self._fallback = np.clip(sol.deltas, -g.max_steer, g.max_steer), t, ""
        elif self._plan is not None and self._fallback != "feedforward":
            self._fallback = "previous_plan"
        else:
            self._plan, self._t_plan, self._fallback = ref_deltas.copy(), t, "feedforward"

    # ------------------------------------------------------------------ the law
    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        g = self.gains
        x, y, theta, phi = state
        direction = 1.0 if g.path_speed >= 0 else -1.0
        pc = self._tracker.coordinates(state, reference, direction)
        path = self._segment(reference)
        key = (id(path), self._tracker.segment)
        if key != self._orientation_key:  # entering a segment: does the car point along its tangent?
            self._orientation = 1.0 if math.cos(pc.theta_p) >= 0.0 else -1.0
            self._orientation_key = key
        speed = g.path_speed * self._orientation
        refs, ref_deltas = self._reference(path, pc.s)
        replan = (self._plan is None or self._t_attempt is None or key != self._plan_key
                  or t < self._t_attempt - _EPS_T or t - self._t_attempt >= g.replan_period - _EPS_T)
        if replan:
            z0 = np.array([x, y, refs[0, 2] + wrap_angle(theta - refs[0, 2])])
            self._solve(t, z0, phi, refs, ref_deltas, speed)
            self._plan_key = key
        delta = self._planned(t)
        v2 = steering_rate_to(delta, phi, g.servo_gain, g.max_steer)
        last = self._last
        diagnostics: dict[str, float | str] = {
            "s": pc.s, "d": pc.d, "theta_p": pc.theta_p, "curvature": pc.c, "delta": delta,
            "delta_ref": float(ref_deltas[0]), "orientation": self._orientation, "replanned": 1.0 if replan else 0.0,
            "solves": float(self._solves), "solve_time_max_ms": self._max_ms,
        }
        if last is not None:
            diagnostics.update(solve_time_ms=last.solve_time_ms, solve_iterations=float(last.iterations),
                               osqp_status=last.status)
        guard = f"mpc_fallback_{self._fallback}" if self._fallback else ""
        return StrategyOutput(speed, v2, diagnostics, guard=guard)

    # ------------------------------------------------------------------ the batch path
    def _batch_row(self) -> "Mpc":
        """A fresh scalar law with this one's wheelbase and gains (one run's solver and plan)."""
        row = object.__new__(type(self))
        row.wheelbase, row.gains = self.wheelbase, self.gains
        row.reset()
        return row

    def batch_command(self, t: float, states: np.ndarray, references: Any
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """:meth:`command` for N runs at once: (v1, v2, guards), no diagnostics.

        ``states`` is ``[N, 4]``, ``references`` one SampledPath or PathSequence per run. The path
        tracker, orientation, replanning clock, plan lookup and servo are numpy over the runs; at a
        replan instant each replanning run solves its own warm-started QP (eq. (4) discretised) on
        the scalar's inputs (:mod:`car_control.strategies._batch_mpc`). Guards
        ``mpc_fallback_previous_plan`` / ``mpc_fallback_feedforward`` as :meth:`command` reports them.
        """
        batch = getattr(self, "_batch", None)
        if batch is None:
            batch = self._batch = BatchMpc(self._batch_row, self.gains, self.wheelbase)
        return batch.command(t, states, references)

    def batch_reset(self, rows: np.ndarray) -> None:
        """:meth:`reset` for the runs of boolean mask ``rows`` (tracker, orientation, plan, cold solver)."""
        batch = getattr(self, "_batch", None)
        if batch is not None:
            batch.reset(rows)


STRATEGY = Mpc
