"""The batch path of :class:`car_control.strategies.mpc.Mpc`: N MPC runs advanced together (pure, numpy).

What happens every control step is vectorised over the runs, in the scalar ``Mpc.command``'s
operation order: the projection of the rear axle on the path (path coordinates (14),
:class:`~car_control.reference.batch_path_sequence.BatchPathSequenceTracker`, across cusps), the
orientation o = sign(cos(theta_p)) taken when a run enters a segment, the drive speed
v1 = o path_speed, the replanning clock, the plan lookup delta = plan[run, j(t)] (the zero-order
hold of the discretised eq. (4)) and the steering servo v2 = k_phi (sat(delta) - phi).

At a replan instant only the runs that replan are visited, one by one: each run keeps its own
scalar ``Mpc`` (its warm-started OSQP problem, its plan and fallback state, exactly what the scalar
law keeps), and its reference horizon, initial state and solve are the scalar's own methods on the
scalar's inputs, so each run's solution is the one the scalar ``command()`` finds. The horizon
reference (``_reference``: N+1 path evaluations), which the scalar also computes every step for its
diagnostics, is computed here only at the replan instants (the batch returns no diagnostics).
"""
from __future__ import annotations

import math
from typing import Any, Callable, Sequence

import numpy as np

from car_common.frames import wrap_angle
from car_control.reference.batch_path import BatchPath
from car_control.reference.batch_path_sequence import BatchPathSequenceTracker
from car_control.reference.path import PathSequence
from car_control.strategies import _batch_steering

#: Small time tolerance of the replanning clock, s (``mpc._EPS_T``).
_EPS_T = 1e-9

#: The fallback kinds of the scalar law (``Mpc._fallback``) and their codes here.
FALLBACKS = ("", "previous_plan", "feedforward")


class BatchMpc:
    """Per-run state of N MPC runs on their references (one ``Mpc`` per run for the solves)."""

    def __init__(self, make_row: Callable[[], Any], gains: Any, wheelbase: float):
        self._make_row = make_row
        self.gains = gains
        self._wheelbase = wheelbase
        self._paths: dict[int, BatchPath] = {}
        self.tracker = BatchPathSequenceTracker()
        self._refs: object | None = None

    def _bind(self, references: Sequence[Any]) -> None:
        """A new set of references: every run starts afresh (as a new scalar ``Mpc``)."""
        n, h = len(references), self.gains.horizon
        self._refs = references
        self.rows = [self._make_row() for _ in range(n)]
        self.dirty = np.zeros(n, dtype=bool)            # reset() pending on the run's scalar law
        self.has_plan = np.zeros(n, dtype=bool)
        self.plan = np.zeros((n, h))
        self.t_plan = np.zeros(n)
        self.t_attempt = np.zeros(n)
        self.plan_key = np.full(n, -1, dtype=np.int64)
        self.orientation = np.ones(n)
        self.orientation_key = np.full(n, -1, dtype=np.int64)
        self.fallback = np.zeros(n, dtype=np.int64)
        self.tracker.reset()

    def reset(self, rows: np.ndarray) -> None:
        """``Mpc.reset()`` for the runs of boolean mask ``rows``: tracker, orientation, plan and solver."""
        if self._refs is None:
            return
        rows = np.asarray(rows, dtype=bool)
        self.tracker.reset(rows)
        self.dirty |= rows
        self.has_plan &= ~rows
        self.plan_key = np.where(rows, -1, self.plan_key)
        self.orientation = np.where(rows, 1.0, self.orientation)
        self.orientation_key = np.where(rows, -1, self.orientation_key)
        self.fallback = np.where(rows, 0, self.fallback)

    def _horizon(self, rows: np.ndarray, references: Sequence[Any], segment: np.ndarray, s: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """``Mpc._reference`` for the runs ``rows`` (indices): r_0 .. r_N [R, N+1, 3] and
        delta_ref_0 .. delta_ref_{N-1} [R, N] along the horizon s_k = s_0 + path_speed k step,
        r_k = (x(s_k), y(s_k), theta_t(s_k) (+ pi when o = -1)), delta_ref_k = sat(atan(o l c(s_k))),
        the headings unwrapped along the horizon (one numpy evaluation per distinct path)."""
        g, n = self.gains, self.gains.horizon
        ks = np.array([g.path_speed * k * g.step for k in range(n + 1)])
        sk = s[rows][:, None] + ks[None, :]
        o = self.orientation[rows]
        x, y, th, c = (np.empty(sk.shape) for _ in range(4))
        paths: dict[int, tuple[Any, list[int]]] = {}
        for i, r in enumerate(rows):
            ref = references[r]
            path = ref.segments[segment[r]] if isinstance(ref, PathSequence) else ref
            paths.setdefault(id(path), (path, []))[1].append(i)
        for path, members in paths.values():
            bp = self._paths.get(id(path))
            if bp is None or bp.path is not path:
                bp = self._paths[id(path)] = BatchPath(path)
            sel = np.asarray(members)
            got = bp.evaluate(sk[sel].ravel(), 4)
            for out, v in zip((x, y, th, c), got):
                out[sel] = v.reshape(len(sel), n + 1)
        flip = np.where(o > 0, 0.0, math.pi)
        refs = np.empty((len(rows), n + 1, 3))
        refs[:, :, 0], refs[:, :, 1] = x, y
        refs[:, :, 2] = np.unwrap(th + flip[:, None], axis=1)
        deltas = _batch_steering.clip(np.arctan(self._wheelbase * c * o[:, None]), g.max_steer)
        return refs, deltas[:, :n]

    def _solve_row(self, r: int, t: float, state: np.ndarray, refs: np.ndarray, ref_deltas: np.ndarray,
                   orientation: float, speed: float) -> None:
        """The scalar ``command()``'s replan of run ``r``: z0 on the heading branch of r_0, the QP solve."""
        law = self.rows[r]
        if self.dirty[r]:
            law.reset()
            self.dirty[r] = False
        law._orientation = orientation
        x, y, theta, phi = (float(v) for v in state)
        z0 = np.array([x, y, refs[0, 2] + wrap_angle(theta - refs[0, 2])])
        law._solve(t, z0, phi, refs, ref_deltas, speed)
        self.plan[r] = law._plan
        self.t_plan[r] = law._t_plan
        self.t_attempt[r] = t
        self.fallback[r] = FALLBACKS.index(law._fallback)

    def command(self, t: float, states: np.ndarray, references: Sequence[Any]
                ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """(v1, v2, guards) of ``Mpc.command`` for every run (see the module docstring)."""
        g = self.gains
        if references is not self._refs or len(references) != len(self.rows):
            self._bind(references)
        direction = 1.0 if g.path_speed >= 0 else -1.0
        s, _d, theta_p, phi, _c, _dc, _ddc = self.tracker.coordinates(states, references, direction)
        _start, _end, segment, _count = self.tracker.bounds()
        entering = segment != self.orientation_key
        if entering.any():   # entering a segment: does the car point along its tangent?
            self.orientation = np.where(entering, np.where(np.cos(theta_p) >= 0.0, 1.0, -1.0), self.orientation)
            self.orientation_key = segment.copy()
        speed = g.path_speed * self.orientation
        with np.errstate(invalid="ignore"):
            replan = (~self.has_plan | (segment != self.plan_key) | (t < self.t_attempt - _EPS_T)
                      | (t - self.t_attempt >= g.replan_period - _EPS_T))
        if replan.any():
            rows = np.flatnonzero(replan)
            refs, ref_deltas = self._horizon(rows, references, segment, s)
            for i, r in enumerate(rows):   # the QP solves: one warm-started problem per run
                self._solve_row(int(r), t, states[r], refs[i], ref_deltas[i], float(self.orientation[r]),
                                float(speed[r]))
            self.has_plan |= replan
            self.plan_key = np.where(replan, segment, self.plan_key)
        j = np.floor((t - self.t_plan) / g.step + _EPS_T)
        j = np.minimum(np.maximum(j, 0), g.horizon - 1).astype(np.int64)
        delta = self.plan[np.arange(len(j)), j]
        v2 = _batch_steering.steering_rate_to(delta, phi, g.servo_gain, g.max_steer)
        guards = {f"mpc_fallback_{kind}": self.fallback == code for code, kind in enumerate(FALLBACKS) if code}
        return speed, v2, guards
