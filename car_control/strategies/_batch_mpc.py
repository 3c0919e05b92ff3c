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
from car_control.strategies._mpc_qp import NX

#: Small time tolerance of the replanning clock, s (``mpc._EPS_T``).
_EPS_T = 1e-9

#: The fallback kinds of the scalar law (``Mpc._fallback``) and their codes here.
FALLBACKS = ("", "previous_plan", "feedforward")


def _templates(qp: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The entries of ``SteeringQp._data`` that do not depend on the run: P's steering block, A's
    identity and bound entries, the bounds of |delta_k| and of the rate rows k >= 1 (same operations)."""
    w, n = qp.w, qp.w.horizon
    P = np.zeros((qp.n_var, qp.n_var))
    for k in range(n):
        i = qp._iu(k)
        P[i, i] += 2.0 * w.r_steer
        P[i, i] += 2.0 * w.r_steer_rate
        if k:
            P[i - 1, i - 1] += 2.0 * w.r_steer_rate
            P[i - 1, i] += -2.0 * w.r_steer_rate
            P[i, i - 1] += -2.0 * w.r_steer_rate
    A = np.zeros((qp.n_con, qp.n_var))
    lo = np.zeros(qp.n_con)
    hi = np.zeros(qp.n_con)
    for k in range(n):
        A[NX * k:NX * k + NX, qp._iz(k + 1):qp._iz(k + 1) + NX] = np.eye(NX)
    dmax, rate = w.max_steer, w.max_steer_rate * w.dt
    for k in range(n):
        A[NX * n + k, qp._iu(k)] = 1.0
        lo[NX * n + k], hi[NX * n + k] = -dmax, dmax
        row = NX * n + n + k
        A[row, qp._iu(k)] = 1.0
        if k:
            A[row, qp._iu(k - 1)] = -1.0
            lo[row], hi[row] = -rate, rate
    return P, A, lo, hi


def batch_qp_data(qp: Any, templates: tuple, z0: np.ndarray, delta_prev: np.ndarray, tau: np.ndarray,
                  refs: np.ndarray, ref_deltas: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, ...]:
    """``SteeringQp._data`` for R runs linearised about the reference (bar z_k = r_k, bar delta_k =
    delta_ref_k): dense P [R, n_var, n_var], q, A, l, u, the same operations in the same order
    (the jacobians of the midpoint step of eq. (4) elementwise; the 3x3 products per run and step)."""
    w, n, l_ = qp.w, qp.w.horizon, qp.wheelbase
    m = len(z0)
    p0, a0, lo0, hi0 = templates
    P = np.repeat(p0[None], m, axis=0)
    q = np.zeros((m, qp.n_var))
    A = np.repeat(a0[None], m, axis=0)
    lo = np.repeat(lo0[None], m, axis=0)
    hi = np.repeat(hi0[None], m, axis=0)
    qd = np.diag([w.q_longitudinal, w.q_lateral, w.q_heading])
    th = refs[:, 1:, 2]
    c, s = np.cos(th), np.sin(th)
    rot = np.zeros((m, n, 3, 3))
    rot[..., 0, 0], rot[..., 0, 1], rot[..., 1, 0], rot[..., 1, 1], rot[..., 2, 2] = c, s, -s, c, 1.0
    d_prev = np.clip(delta_prev, -w.max_steer, w.max_steer)
    # jacobians() and step() of every (run, k), elementwise
    zb, db = refs[:, :n], ref_deltas
    hh = h[:, None]
    t = np.tan(db)
    beta = zb[..., 2] + 0.5 * hh * t / l_
    sb, cb = np.sin(beta), np.cos(beta)
    ak = np.zeros((m, n, 3, 3))
    ak[..., 0, 0], ak[..., 1, 1], ak[..., 2, 2] = 1.0, 1.0, 1.0
    ak[..., 0, 2], ak[..., 1, 2] = -hh * sb, hh * cb
    dk = hh * (1.0 + t * t) / l_
    bk = np.stack([-0.5 * hh * sb * dk, 0.5 * hh * cb * dk, dk], axis=-1)
    kk = np.tan(db) / l_
    beta2 = zb[..., 2] + 0.5 * hh * kk
    f = np.stack([zb[..., 0] + hh * np.cos(beta2), zb[..., 1] + hh * np.sin(beta2), zb[..., 2] + hh * kk], axis=-1)
    azb = np.empty((m, n, 3))
    for r in range(m):   # the 3x3 products of one run, as _data computes them
        for k in range(n):
            tk = rot[r, k]
            qk = tk.T @ qd @ tk
            i = qp._iz(k + 1)
            P[r, i:i + NX, i:i + NX] = 2.0 * qk
            q[r, i:i + NX] = -2.0 * qk @ refs[r, k + 1]
            azb[r, k] = ak[r, k] @ zb[r, k]
    rhs = f - azb - bk * db[..., None]
    for r in range(m):
        rhs[r, 0] = rhs[r, 0] + ak[r, 0] @ z0[r]
    for k in range(n):
        i = qp._iu(k)
        q[:, i] += -2.0 * w.r_steer * ref_deltas[:, k]
        if k == 0:
            q[:, i] += -2.0 * w.r_steer_rate * d_prev
        r0 = NX * k
        if k:
            A[:, r0:r0 + NX, qp._iz(k):qp._iz(k) + NX] = -ak[:, k]
        A[:, r0:r0 + NX, qp._iu(k)] = -bk[:, k]
        lo[:, r0:r0 + NX] = rhs[:, k]
        hi[:, r0:r0 + NX] = rhs[:, k]
    first = w.max_steer_rate * np.minimum(np.maximum(tau, 0.0), w.dt)
    row = NX * n + n
    lo[:, row], hi[:, row] = d_prev - first, d_prev + first
    return P, q, A, lo, hi


class _Given:
    """Stands for ``SteeringQp._data`` on one solve: returns the data built for it beforehand."""

    def __init__(self, data: tuple):
        self.data = data

    def __call__(self, *_args: Any) -> tuple:
        return self.data


class BatchMpc:
    """Per-run state of N MPC runs on their references (one ``Mpc`` per run for the solves)."""

    def __init__(self, make_row: Callable[[], Any], gains: Any, wheelbase: float):
        self._make_row = make_row
        self.gains = gains
        self._wheelbase = wheelbase
        self._paths: dict[int, BatchPath] = {}
        self._templates: tuple | None = None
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

    def _solve_rows(self, rows: np.ndarray, t: float, states: np.ndarray, refs: np.ndarray,
                    ref_deltas: np.ndarray, speed: np.ndarray) -> None:
        """The scalar ``command()``'s replan of the runs ``rows``: z0 on the heading branch of r_0,
        then each run's own ``Mpc._solve`` (its warm-started QP); linearised about the reference, the
        QP data of all these runs is built at once (:func:`batch_qp_data`) and handed to each solve."""
        g = self.gains
        laws = []
        z0 = np.empty((len(rows), NX))
        delta_prev, tau = np.empty(len(rows)), np.empty(len(rows))
        for i, r in enumerate(rows):
            law = self.rows[r]
            if self.dirty[r]:
                law.reset()
                self.dirty[r] = False
            law._orientation = float(self.orientation[r])
            x, y, theta, phi = (float(v) for v in states[r])
            z0[i] = (x, y, refs[i, 0, 2] + wrap_angle(theta - refs[i, 0, 2]))
            if law._plan is None:
                delta_prev[i], tau[i] = phi, g.step
            else:
                delta_prev[i], tau[i] = law._planned(t), t - (law._t_plan + law._index(t) * g.step)
            laws.append((law, phi))
        data = None
        if g.linearization == "reference":
            qp = laws[0][0]._qp
            if self._templates is None:
                self._templates = _templates(qp)
            data = batch_qp_data(qp, self._templates, z0, delta_prev, tau, refs, ref_deltas, speed[rows] * qp.w.dt)
        for i, (r, (law, phi)) in enumerate(zip(rows, laws)):
            if data is not None:
                law._qp._data = _Given(tuple(d[i] for d in data))
            try:
                law._solve(t, z0[i].copy(), phi, refs[i], ref_deltas[i], float(speed[r]))
            finally:
                law._qp.__dict__.pop("_data", None)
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
            self._solve_rows(rows, t, states, refs, ref_deltas, speed)
            self.has_plan |= replan
            self.plan_key = np.where(replan, segment, self.plan_key)
        j = np.floor((t - self.t_plan) / g.step + _EPS_T)
        j = np.minimum(np.maximum(j, 0), g.horizon - 1).astype(np.int64)
        delta = self.plan[np.arange(len(j)), j]
        v2 = _batch_steering.steering_rate_to(delta, phi, g.servo_gain, g.max_steer)
        guards = {f"mpc_fallback_{kind}": self.fallback == code for code, kind in enumerate(FALLBACKS) if code}
        return speed, v2, guards
