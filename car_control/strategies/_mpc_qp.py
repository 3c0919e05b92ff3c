"""The quadratic program of the ``mpc`` strategy: linear time-varying MPC of the kinematic car (pure).

Model: eq. (4) of the chapter for the rear-axle midpoint, with the steering ANGLE delta as input and
the drive speed v fixed over the horizon (seed notes, "Path-tracking baselines", linear MPC;
PythonRobotics' ``model_predictive_speed_and_steer_control``)::

    x' = v cos(theta),   y' = v sin(theta),   theta' = v tan(delta) / l

discretised over a step dt with the midpoint (RK2) rule, h = v dt, beta = theta + h tan(delta) / (2 l)::

    z+ = f(z, delta) = (x + h cos(beta), y + h sin(beta), theta + h tan(delta) / l)

(for a constant delta this is exact in heading and direction, and the chord length is off by
h (h tan(delta)/l)^2 / 24: 4e-5 m per step on a 3 m circle at 1 m/s with dt = 0.2 s; the plain
Euler rule would be off by h^2 tan(delta) / (2 l) = 7 mm sideways, which the MPC would steer against).
It is linearised about a trajectory (z_bar_k, delta_bar_k) (Paden et al. 2016, Sect. V-C; the
reference or the previous solution)::

    z_{k+1} = f(z_bar_k, delta_bar_k) + A_k (z_k - z_bar_k) + B_k (delta_k - delta_bar_k)
    A_k = [[1, 0, -h sin b], [0, 1, h cos b], [0, 0, 1]]
    B_k = (h/l) sec^2(delta) (-(h/2) sin b, (h/2) cos b, 1)

The QP over w = (z_1 .. z_N, delta_0 .. delta_{N-1}) (OSQP's form 1/2 w'Pw + q'w, l <= Aw <= u)::

    min  sum_{k=1..N} (z_k - r_k)' Q_k (z_k - r_k)                  path-frame state error
       + r sum_{k=0..N-1} (delta_k - delta_ref_k)^2                 deviation from the feedforward
       + r_d sum_{k=0..N-1} (delta_k - delta_{k-1})^2               input rate
    s.t. the linearised model (equalities), |delta_k| <= delta_max,
         |delta_k - delta_{k-1}| <= delta_rate_max dt  (k >= 1),
         |delta_0 - delta_{-1}| <= delta_rate_max tau

where delta_{-1} is the steering angle commanded now (the measured phi on a first solve) and tau
(<= dt) the time it has been held: re-solving every tau < dt, the commanded angle then changes by
at most delta_rate_max tau per re-solve, so its rate stays within the bound.

with Q_k = T_k' diag(q_lon, q_lat, q_theta) T_k, T_k the rotation into the reference's tangent frame
at step k (so the weights are on the along-path, lateral and heading errors). The input cost is on
the deviation from the curvature feedforward delta_ref = atan(l kappa) rather than on delta itself
(PythonRobotics' R u'u), so a curved path is tracked without a steady-state offset.

The sparsity pattern of P and A is fixed by (N, weights): :class:`SteeringQp` sets OSQP up once and
afterwards only updates the values (``Px``, ``Ax``, ``q``, ``l``, ``u``), warm-started from the
previous solution.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sparse

NX = 3  # state (x, y, theta)


def step(z: np.ndarray, delta: float, h: float, wheelbase: float) -> np.ndarray:
    """f(z, delta): one midpoint (RK2) step of length h = v dt (m) of the kinematic model (4)."""
    k = math.tan(delta) / wheelbase
    beta = z[2] + 0.5 * h * k
    return np.array([z[0] + h * math.cos(beta), z[1] + h * math.sin(beta), z[2] + h * k])


def jacobians(z: np.ndarray, delta: float, h: float, wheelbase: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) = (df/dz, df/ddelta) of :func:`step` at (z, delta)."""
    t = math.tan(delta)
    beta = z[2] + 0.5 * h * t / wheelbase
    sb, cb = math.sin(beta), math.cos(beta)
    a = np.array([[1.0, 0.0, -h * sb], [0.0, 1.0, h * cb], [0.0, 0.0, 1.0]])
    dk = h * (1.0 + t * t) / wheelbase  # d(h tan(delta)/l)/d delta
    b = np.array([-0.5 * h * sb * dk, 0.5 * h * cb * dk, dk])
    return a, b


def rollout(z0: np.ndarray, deltas: np.ndarray, h: float, wheelbase: float) -> np.ndarray:
    """States z_0 .. z_N of the model from z0 under deltas (N,)."""
    out = np.empty((len(deltas) + 1, NX))
    out[0] = z0
    for k, d in enumerate(deltas):
        out[k + 1] = step(out[k], float(d), h, wheelbase)
    return out


@dataclass(frozen=True)
class QpWeights:
    """Weights and limits of the QP (SI units)."""

    horizon: int               # N steps
    dt: float                  # step, s
    q_longitudinal: float      # along-path position error, 1/m^2
    q_lateral: float           # lateral position error, 1/m^2
    q_heading: float           # heading error, 1/rad^2
    r_steer: float             # (delta - delta_ref)^2, 1/rad^2
    r_steer_rate: float        # (delta_k - delta_{k-1})^2, 1/rad^2
    max_steer: float           # |delta| bound, rad
    max_steer_rate: float      # |delta'| bound, rad/s


@dataclass
class QpSolution:
    """A solve: the planned steering angles, the predicted states, OSQP's status and timing."""

    deltas: np.ndarray     # delta_0 .. delta_{N-1}, rad
    states: np.ndarray     # z_1 .. z_N
    status: str            # OSQP status text ("solved", "maximum iterations reached", ...)
    ok: bool               # solved (or solved inaccurately) with a finite solution
    iterations: int
    solve_time_ms: float   # wall time of building the data and solving, ms


def _tangent_rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


class SteeringQp:
    """The MPC's QP on one OSQP solver object, set up on the first solve and then updated."""

    #: OSQP settings: tight tolerances and polishing, so a warm-started solve equals a cold one to
    #: about 1e-7 rad; adaptive rho at a fixed iteration interval (not a wall-time fraction), so a
    #: solve is reproducible.
    SETTINGS = dict(verbose=False, eps_abs=1e-7, eps_rel=1e-7, polishing=True, max_iter=4000,
                    adaptive_rho_interval=25, warm_starting=True)

    def __init__(self, weights: QpWeights, wheelbase: float):
        self.w = weights
        self.wheelbase = wheelbase
        n = weights.horizon
        self.n_var = NX * n + n
        self.n_con = NX * n + 2 * n
        self._p_mask, self._a_mask = self._patterns()
        p = sparse.triu(sparse.csc_matrix(self._p_mask.astype(float)), format="csc")
        a = sparse.csc_matrix(self._a_mask.astype(float))
        p.sort_indices()
        a.sort_indices()
        # Position of every structural entry in CSC order (rows, cols), to read values from dense.
        self._p_idx = self._csc_positions(p)
        self._a_idx = self._csc_positions(a)
        self._p_struct, self._a_struct = p, a
        self._solver: osqp.OSQP | None = None

    # ------------------------------------------------------------------ structure
    def _iz(self, k: int) -> int:
        """Column of z_k (k = 1..N)."""
        return NX * (k - 1)

    def _iu(self, k: int) -> int:
        """Column of delta_k (k = 0..N-1)."""
        return NX * self.w.horizon + k

    def _patterns(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.w.horizon
        pm = np.zeros((self.n_var, self.n_var), dtype=bool)
        for k in range(1, n + 1):
            i = self._iz(k)
            pm[i:i + NX, i:i + NX] = True
        for k in range(n):
            i = self._iu(k)
            pm[i, i] = True
            if k + 1 < n:
                pm[i, i + 1] = pm[i + 1, i] = True
        am = np.zeros((self.n_con, self.n_var), dtype=bool)
        for k in range(n):  # z_{k+1} - A_k z_k - B_k delta_k
            r = NX * k
            am[r:r + NX, self._iz(k + 1):self._iz(k + 1) + NX] = np.eye(NX, dtype=bool)
            if k >= 1:
                am[r:r + NX, self._iz(k):self._iz(k) + NX] = np.array(
                    [[1, 0, 1], [0, 1, 1], [0, 0, 1]], dtype=bool)
            am[r:r + NX, self._iu(k)] = True
        for k in range(n):
            am[NX * n + k, self._iu(k)] = True                # |delta_k| <= max
            am[NX * n + n + k, self._iu(k)] = True            # rate
            if k >= 1:
                am[NX * n + n + k, self._iu(k - 1)] = True
        return pm, am

    @staticmethod
    def _csc_positions(m: sparse.csc_matrix) -> tuple[np.ndarray, np.ndarray]:
        cols = np.repeat(np.arange(m.shape[1]), np.diff(m.indptr))
        return m.indices.copy(), cols

    # ------------------------------------------------------------------ data
    def _data(self, z0: np.ndarray, delta_prev: float, tau: float, ref_states: np.ndarray, ref_deltas: np.ndarray,
              bar_states: np.ndarray, bar_deltas: np.ndarray, h: float):
        """Dense P, q, A, l, u of the QP (see the module docstring)."""
        w, n, l_ = self.w, self.w.horizon, self.wheelbase
        P = np.zeros((self.n_var, self.n_var))
        q = np.zeros(self.n_var)
        qd = np.diag([w.q_longitudinal, w.q_lateral, w.q_heading])
        for k in range(1, n + 1):
            t = _tangent_rotation(float(ref_states[k, 2]))
            qk = t.T @ qd @ t
            i = self._iz(k)
            P[i:i + NX, i:i + NX] = 2.0 * qk
            q[i:i + NX] = -2.0 * qk @ ref_states[k]
        d_prev = float(np.clip(delta_prev, -w.max_steer, w.max_steer))
        for k in range(n):
            i = self._iu(k)
            P[i, i] += 2.0 * w.r_steer
            q[i] += -2.0 * w.r_steer * ref_deltas[k]
            # rate term (delta_k - delta_{k-1})^2: delta_{-1} is a constant
            P[i, i] += 2.0 * w.r_steer_rate
            if k == 0:
                q[i] += -2.0 * w.r_steer_rate * d_prev
            else:
                P[i - 1, i - 1] += 2.0 * w.r_steer_rate
                P[i - 1, i] += -2.0 * w.r_steer_rate
                P[i, i - 1] += -2.0 * w.r_steer_rate
        A = np.zeros((self.n_con, self.n_var))
        lo = np.zeros(self.n_con)
        hi = np.zeros(self.n_con)
        for k in range(n):
            r = NX * k
            zb, db = bar_states[k], float(bar_deltas[k])
            ak, bk = jacobians(zb, db, h, l_)
            rhs = step(zb, db, h, l_) - ak @ zb - bk * db
            A[r:r + NX, self._iz(k + 1):self._iz(k + 1) + NX] = np.eye(NX)
            if k == 0:
                rhs = rhs + ak @ z0
            else:
                A[r:r + NX, self._iz(k):self._iz(k) + NX] = -ak
            A[r:r + NX, self._iu(k)] = -bk
            lo[r:r + NX] = hi[r:r + NX] = rhs
        dmax, rate = w.max_steer, w.max_steer_rate * w.dt
        for k in range(n):
            A[NX * n + k, self._iu(k)] = 1.0
            lo[NX * n + k], hi[NX * n + k] = -dmax, dmax
            row = NX * n + n + k
            A[row, self._iu(k)] = 1.0
            if k == 0:
                first = w.max_steer_rate * min(max(tau, 0.0), w.dt)
                lo[row], hi[row] = d_prev - first, d_prev + first
            else:
                A[row, self._iu(k - 1)] = -1.0
                lo[row], hi[row] = -rate, rate
        return P, q, A, lo, hi

    # ------------------------------------------------------------------ solve
    def reset(self) -> None:
        """Drop the solver (and so the warm start and OSQP's adapted rho): the next solve is cold."""
        self._solver = None

    def solve(self, z0: np.ndarray, delta_prev: float, tau: float, speed: float, ref_states: np.ndarray,
              ref_deltas: np.ndarray, bar_states: np.ndarray, bar_deltas: np.ndarray,
              warm: np.ndarray | None = None) -> QpSolution:
        """Solve from state ``z0`` (x, y, theta; theta on the branch of ``ref_states[0, 2]``), with
        ``delta_prev`` (rad) the steering angle commanded for the last ``tau`` s (clipped to [0, dt]),
        at drive ``speed`` v (m/s), towards ``ref_states`` (N+1, 3: r_0 .. r_N) and ``ref_deltas``
        (N,), linearised about ``bar_states`` (N, 3: z_bar_0 .. z_bar_{N-1}) and ``bar_deltas`` (N,).
        ``warm``: a primal start (n_var,); without it OSQP starts from the previous solution."""
        start = time.perf_counter()
        h = speed * self.w.dt
        P, q, A, lo, hi = self._data(z0, delta_prev, tau, ref_states, ref_deltas, bar_states, bar_deltas, h)
        px = P[self._p_idx]
        ax = A[self._a_idx]
        if self._solver is None:
            p, a = self._p_struct.copy(), self._a_struct.copy()
            p.data, a.data = px, ax
            self._solver = osqp.OSQP()
            self._solver.setup(p, q, a, lo, hi, **self.SETTINGS)
        else:
            self._solver.update(q=q, l=lo, u=hi, Px=px, Ax=ax)
        if warm is not None:
            self._solver.warm_start(x=warm)
        res = self._solver.solve(raise_error=False)
        elapsed_ms = 1e3 * (time.perf_counter() - start)
        x = np.asarray(res.x, dtype=float) if res.x is not None else np.full(self.n_var, np.nan)
        status_val = res.info.status_val
        ok = (status_val in (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
              and x.shape == (self.n_var,) and bool(np.all(np.isfinite(x))))
        n = self.w.horizon
        deltas = x[NX * n:] if ok else np.full(n, np.nan)
        states = x[:NX * n].reshape(n, NX) if ok else np.full((n, NX), np.nan)
        if not ok:
            self.reset()  # a failed solve leaves no warm start behind
        return QpSolution(deltas, states, str(res.info.status), ok, int(res.info.iter), elapsed_ms)
