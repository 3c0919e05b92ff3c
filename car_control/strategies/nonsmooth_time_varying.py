"""Nonsmooth time-varying feedback by backstepping: Sect. 4.2, eqs. (77)-(88), general (2, n) chains.

Chained system (76): x1' = u1, x2' = u2, x_j' = x_{j-1} u1 (j = 3..n), X = (x1, X2), X2 = (x2..xn).

- (77)/(85) u1 = k(X(t_h)) f(t) on [t_h, t_h+1), t_h = h T, with f = (1 - cos w t)/2 (78), T = 2 pi/w.
- (88) k(X) = sat(-beta [x1 + sgn(x1) G(X2)], K), G = kappa |X2|^(1/(2(n-2))), sgn(0) = 1,
  beta = 1/int_{t_h}^{t_h+1} f = w/pi.
- (82) x_n^d = 0, k f x_{j-1}^d = -lambda_j f^(2j-3) (x_j - x_j^d) + d/dt x_j^d (j = 3..n), whose
  solution is (83) x_i^d = f^(2(i-1)) sum_{j>i} g_ij k^-(j-i) x_j with the recursion (84)::

      g_{n-1,n} = -lambda_n,   g_{i-1,i} = -lambda_i + f^2 g_{i,i+1},
      g_{i-1,j} = g_ij (lambda_i f^(2(i-1)) + 2(i-1) f') + f (g_ij' + f g_{i,j+1})   (j > i),
      g_ip = 0 for p <= i or p = n + 1,

  where g_ij' is the total time derivative (g_ij is a polynomial in f, f', f'', ...).
- (81)/(86) u2 = -lambda2 (x2 - x2^d) + d/dt x2^d = sum_j Gamma_j x_j,
  Gamma_2 = -lambda2 + f^3 g23, Gamma_j = f (lambda2 f g2j + 2 f' g2j + f g2j' + f^2 g2,j+1) / k^(j-2).

The g_ij are built symbolically (exact polynomials in the derivatives of f, see :class:`FPoly`) for any
n >= 3 and evaluated numerically. For the car (n = 4) they reduce to g23 = -lambda3 - lambda4 f^2,
g24 = -lambda4 (lambda3 f^4 + 4 f'), checked in the tests. Chapter gains: K = 2, w = 1, kappa = 3,
lambda2 = lambda3 = lambda4 = 1.

Sampling rule: k is recomputed at the first call whose time satisfies
``floor(t/T + 1e-9) != h_current`` (a tolerance of 1e-9 periods absorbs rounding of t = h T accumulated
from control periods), so u1 = k f can change sign only at (the first control instant at or just
after) a multiple of T, where f is 0 (or O(dt^2)). The car inputs come from (9) in the goal frame.

Guards: k = 0 happens only at X(t_h) = 0; then u1 = 0 and u2 = -lambda2 x2 (guard ``k_zero``).
|theta| near pi/2 in the goal frame: cosine clamped (guard ``chained_singularity``), as in
:mod:`car_control.strategies.smooth_time_varying`.

Batch path: :meth:`NonsmoothTimeVarying.batch_command` for N runs at once (each run with its own
sampled k and interval; for :mod:`car_tools.batch_run`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from car_common.frames import to_frame
from car_control.reference.kinds import ReferenceKind
from car_control.reference.types import Goal
from car_control.strategies._batch_chained import distinct_references, libm_pow, per_run
from car_control.strategies.base import State, Strategy, StrategyOutput, gain
from car_control.strategies.smooth_time_varying import chained_to_car, goal_chained_state

Monomial = tuple[int, ...]  # exponents of (f, f', f'', ...)


class FPoly:
    """A polynomial in f and its time derivatives: {exponents: coefficient}."""

    def __init__(self, terms: dict[Monomial, float] | None = None, order: int = 8):
        self.order = order
        self.terms = {m: c for m, c in (terms or {}).items() if c != 0.0}

    @classmethod
    def const(cls, value: float, order: int) -> "FPoly":
        return cls({(0,) * order: float(value)}, order)

    @classmethod
    def deriv_power(cls, m: int, power: int, coeff: float, order: int) -> "FPoly":
        """coeff * (f^(m))^power."""
        e = [0] * order
        e[m] = power
        return cls({tuple(e): float(coeff)}, order)

    def __add__(self, other: "FPoly") -> "FPoly":
        out = dict(self.terms)
        for m, c in other.terms.items():
            out[m] = out.get(m, 0.0) + c
        return FPoly(out, self.order)

    def __mul__(self, other: "FPoly") -> "FPoly":
        out: dict[Monomial, float] = {}
        for m1, c1 in self.terms.items():
            for m2, c2 in other.terms.items():
                m = tuple(a + b for a, b in zip(m1, m2))
                out[m] = out.get(m, 0.0) + c1 * c2
        return FPoly(out, self.order)

    def dt(self) -> "FPoly":
        """Total time derivative: d/dt (f^(m))^e = e (f^(m))^(e-1) f^(m+1)."""
        out: dict[Monomial, float] = {}
        for mono, c in self.terms.items():
            for m, e in enumerate(mono):
                if e == 0:
                    continue
                if m + 1 >= self.order:
                    raise ValueError("FPoly order too small for this derivative")
                new = list(mono)
                new[m] -= 1
                new[m + 1] += 1
                key = tuple(new)
                out[key] = out.get(key, 0.0) + c * e
        return FPoly(out, self.order)

    def __call__(self, fvals: Sequence[float]) -> float:
        compiled = self.__dict__.get("_compiled")
        if compiled is None:  # (coefficient, ((m, e), ...)) with the zero exponents dropped
            compiled = [(c, tuple((m, e) for m, e in enumerate(mono) if e)) for mono, c in self.terms.items()]
            self._compiled = compiled
        total = 0.0
        for c, factors in compiled:
            for m, e in factors:
                c *= fvals[m] if e == 1 else fvals[m] ** e
            total += c
        return total

    def is_zero(self) -> bool:
        return not self.terms


class BacksteppingLaw:
    """The u2 law (81)-(86) for a (2, n) chain, n >= 3, with lambdas = (lambda2, ..., lambdan)."""

    def __init__(self, n: int, lambdas: Sequence[float], omega: float):
        if n < 3:
            raise ValueError(f"n must be >= 3, got {n}")
        if len(lambdas) != n - 1 or not all(lam > 0 for lam in lambdas):
            raise ValueError(f"lambdas must be {n - 1} positive numbers (lambda2..lambda{n}), got {lambdas!r}")
        if not omega > 0:
            raise ValueError(f"omega must be > 0 rad/s, got {omega!r}")
        self.n = n
        self.omega = float(omega)
        self.lam = {j: float(lambdas[j - 2]) for j in range(2, n + 1)}
        order = n + 1
        self.order = order
        zero = FPoly({}, order)
        f = FPoly.deriv_power(0, 1, 1.0, order)
        fdot = FPoly.deriv_power(1, 1, 1.0, order)
        g: dict[tuple[int, int], FPoly] = {(n - 1, n): FPoly.const(-self.lam[n], order)}

        def get(i: int, j: int) -> FPoly:
            return g.get((i, j), zero)

        for i in range(n - 1, 2, -1):  # build row i-1 from row i
            lam_i = self.lam[i]
            g[(i - 1, i)] = FPoly.const(-lam_i, order) + f * f * get(i, i + 1)
            factor = FPoly.deriv_power(0, 2 * (i - 1), lam_i, order) + fdot * FPoly.const(2.0 * (i - 1), order)
            for j in range(i + 1, n + 1):
                g[(i - 1, j)] = get(i, j) * factor + f * (get(i, j).dt() + f * get(i, j + 1))
        self.g = g
        self.gdot = {key: poly.dt() for key, poly in g.items()}

    def f_derivatives(self, t: float) -> list[float]:
        """f, f', f'', ... at t for f = (1 - cos w t)/2: f^(m) = -(w^m/2) cos(w t + m pi/2), m >= 1."""
        w = self.omega
        c, s = math.cos(w * t), math.sin(w * t)
        cycle = (c, -s, -c, s)  # cos(w t + m pi/2) for m mod 4
        vals = [0.5 * (1.0 - c)]
        wm = 1.0
        for m in range(1, self.order):
            wm *= w
            vals.append(-0.5 * wm * cycle[m % 4])
        return vals

    def g_value(self, i: int, j: int, fvals: Sequence[float]) -> float:
        poly = self.g.get((i, j))
        return poly(fvals) if poly is not None else 0.0

    def gdot_value(self, i: int, j: int, fvals: Sequence[float]) -> float:
        poly = self.gdot.get((i, j))
        return poly(fvals) if poly is not None else 0.0

    def references(self, k: float, t: float, x: Sequence[float]) -> list[float]:
        """x_i^d for i = 2..n (83) at state x = (x1, ..., xn) (x[0] is x1); index 0 <-> x2^d."""
        fv = self.f_derivatives(t)
        f = fv[0]
        n = self.n
        out = []
        for i in range(2, n):
            total = sum(self.g_value(i, j, fv) * k ** (-(j - i)) * x[j - 1] for j in range(i + 1, n + 1))
            out.append(f ** (2 * (i - 1)) * total)
        out.append(0.0)
        return out

    def gammas(self, k: float, t: float, fvals: Sequence[float] | None = None) -> list[float]:
        """(Gamma_2, ..., Gamma_n) of (86); ``fvals`` = :meth:`f_derivatives` (t) if already known."""
        fv = self.f_derivatives(t) if fvals is None else fvals
        f, fd = fv[0], fv[1]
        lam2 = self.lam[2]
        out = [-lam2 + f ** 3 * self.g_value(2, 3, fv)]
        for j in range(3, self.n + 1):
            g2j = self.g_value(2, j, fv)
            out.append(f * (lam2 * f * g2j + 2.0 * fd * g2j + f * self.gdot_value(2, j, fv)
                            + f * f * self.g_value(2, j + 1, fv)) / k ** (j - 2))
        return out


def sampled_gain(x: Sequence[float], beta: float, kappa: float, saturation: float) -> float:
    """(88): k(X) = sat(-beta [x1 + sgn(x1) kappa |X2|^(1/(2(n-2)))], K), sgn(0) = 1."""
    n = len(x)
    norm = math.sqrt(sum(v * v for v in x[1:]))
    big_g = kappa * norm ** (1.0 / (2.0 * (n - 2)))
    sgn = 1.0 if x[0] >= 0.0 else -1.0
    z = -beta * (x[0] + sgn * big_g)
    return max(-saturation, min(saturation, z))


@dataclass(frozen=True)
class NonsmoothTimeVaryingGains:
    K: float = gain(2.0, "saturation K of k(X) (88), m/s", minimum=0.0, exclusive_minimum=True)
    omega: float = gain(1.0, "angular frequency w of f = (1 - cos w t)/2 (78), rad/s; T = 2 pi/w", minimum=0.0,
                        exclusive_minimum=True)
    kappa: float = gain(3.0, "kappa of G(X2) (88)", minimum=0.0, exclusive_minimum=True)
    lambdas: tuple = gain((1.0, 1.0, 1.0), "lambda2, lambda3, lambda4 of (82)/(84)", length=3, minimum=0.0,
                          exclusive_minimum=True)
    cos_margin: float = gain(0.05, "smallest |cos theta| in the goal frame used by (8)-(9) (guard)", minimum=0.0,
                             maximum=0.5, exclusive_minimum=True)


class NonsmoothTimeVarying(Strategy):
    """Point stabilisation by (85)-(88) on the car's (2, 4) chained form."""

    name = "nonsmooth_time_varying"
    Gains = NonsmoothTimeVaryingGains
    _reference_kind = ReferenceKind.GOAL
    SAMPLE_TOLERANCE = 1e-9  # periods

    def __init__(self, wheelbase: float, gains: Any = None, trailers: Sequence[float] = ()):
        super().__init__(wheelbase, gains, trailers)
        self.law = BacksteppingLaw(4, self.gains.lambdas, self.gains.omega)
        self.period = 2.0 * math.pi / self.gains.omega
        self.beta = self.gains.omega / math.pi

    def reset(self) -> None:
        self._k: float | None = None
        self._interval: int | None = None
        self.sample_times: list[float] = []

    def command(self, t: float, state: State, reference: Any) -> StrategyOutput:
        g = self.gains
        if not isinstance(reference, Goal):
            raise TypeError(f"{self.name} needs a Goal reference, got {type(reference).__name__}")
        x, cos_theta, guard = goal_chained_state(state, reference, self.wheelbase, g.cos_margin)
        interval = math.floor(t / self.period + self.SAMPLE_TOLERANCE)
        if self._k is None or interval != self._interval:
            self._k = sampled_gain(x, self.beta, g.kappa, g.K)
            self._interval = interval
            self.sample_times.append(t)
        k = self._k
        fvals = self.law.f_derivatives(t)
        f = fvals[0]
        if abs(k) < 1e-12:
            u1, u2 = 0.0, -self.law.lam[2] * x[1]
            guard = (guard + " k_zero").strip()
        else:
            u1 = k * f
            u2 = sum(gam * xj for gam, xj in zip(self.law.gammas(k, t, fvals), x[1:]))
        theta = to_frame(state[0], state[1], state[2], reference.x, reference.y, reference.theta)[2]
        v1, v2 = chained_to_car(u1, u2, cos_theta, math.sin(theta), state[3], self.wheelbase)
        diagnostics: dict[str, float | str] = {
            "x1": x[0], "x2": x[1], "x3": x[2], "x4": x[3], "k": k, "f": f, "u1": u1, "u2": u2,
            "sample_time": self.sample_times[-1], "X2_norm": math.sqrt(x[1] ** 2 + x[2] ** 2 + x[3] ** 2),
        }
        return StrategyOutput(v1, v2, diagnostics, guard=guard)

    def batch_command(self, t: float, states: np.ndarray, references: Sequence[Any]
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """:meth:`command` for N runs at once: ``(v1[N], v2[N], guards)`` (numpy, same formulas and
        operation order as (85)-(88) and (9); no diagnostics).

        f and the g_ij (84) depend on t only: evaluated once per call by the scalar code. Each run
        keeps its sampled gain k and the interval it was sampled in; :meth:`batch_reset` forgets them.
        """
        g = self.gains
        ell = self.wheelbase
        goal = self._batch_goals(references)
        # goal_chained_state: to_frame, then (8) with the clamped cosine
        dx, dy = states[:, 0] - goal[:, 0], states[:, 1] - goal[:, 1]
        gc, gs = goal[:, 3], goal[:, 4]
        xf, yf = gc * dx + gs * dy, -gs * dx + gc * dy
        theta = np.mod((states[:, 2] - goal[:, 2]) + math.pi, 2.0 * math.pi) - math.pi
        phi = states[:, 3]
        m = g.cos_margin
        c = np.cos(theta)
        clamped = np.abs(c) < m
        c = np.where(clamped, np.where(c != 0.0, np.copysign(m, c), m), c)
        sth = np.sin(theta)
        x1, x2, x3, x4 = xf, np.tan(phi) / (ell * c * c * c), sth / c, yf
        k = self._batch_gain(t, len(states), x1, x2, x3, x4)
        fv = self.law.f_derivatives(t)
        f, fd = fv[0], fv[1]
        lam2 = self.law.lam[2]
        law = self.law
        gam2 = -lam2 + f ** 3 * law.g_value(2, 3, fv)                                  # (86)
        num = [f * (lam2 * f * law.g_value(2, j, fv) + 2.0 * fd * law.g_value(2, j, fv)
                    + f * law.gdot_value(2, j, fv) + f * f * law.g_value(2, j + 1, fv)) for j in (3, 4)]
        k_zero = np.abs(k) < 1e-12
        k1, k2 = self._batch["k_powers"]   # k ** 1, k ** 2 (as pow rounds them)
        u2 = ((0.0 + gam2 * x2) + num[0] / k1 * x3) + num[1] / k2 * x4
        u1 = np.where(k_zero, 0.0, k * f)                                             # (85)
        u2 = np.where(k_zero, -lam2 * x2, u2)
        sp, cp = np.sin(phi), np.cos(phi)                                             # (9)
        v1 = u1 / c
        v2 = -3.0 * sth * sp * sp * u1 / (ell * c * c) + ell * c * c * c * cp * cp * u2
        return v1, v2, {"chained_singularity": clamped, "k_zero": k_zero}

    def _batch_gain(self, t: float, n: int, x1: np.ndarray, x2: np.ndarray, x3: np.ndarray, x4: np.ndarray
                    ) -> np.ndarray:
        """Per run, k of (88), re-sampled where the run has none or its interval is not the current one."""
        g = self.gains
        st = getattr(self, "_batch", None)
        if st is None or len(st["none"]) != n:
            st = self._batch = {"k": np.zeros(n), "interval": np.zeros(n), "none": np.ones(n, dtype=bool)}
        interval = math.floor(t / self.period + self.SAMPLE_TOLERANCE)
        resample = st["none"] | (st["interval"] != interval)
        if resample.any():   # sampled_gain, elementwise
            norm = np.sqrt(((0.0 + x2 * x2) + x3 * x3) + x4 * x4)
            big_g = g.kappa * libm_pow(norm, 1.0 / (2.0 * (4 - 2)))
            sgn = np.where(x1 >= 0.0, 1.0, -1.0)
            z = -self.beta * (x1 + sgn * big_g)
            z = np.where(z < g.K, z, g.K)           # min(K, z), max(-K, .) as the builtins order them
            z = np.where(z > -g.K, z, -g.K)
            st["k"] = np.where(resample, z, st["k"])
            st["interval"] = np.where(resample, float(interval), st["interval"])
            st["none"] = np.zeros(n, dtype=bool)
            st["k_powers"] = (libm_pow(st["k"], 1), libm_pow(st["k"], 2))
        return st["k"]

    def _batch_goals(self, references: Sequence[Any]) -> np.ndarray:
        """Per run (goal x, y, theta, cos theta, sin theta), [N, 5]; built once per references sequence."""
        cached = getattr(self, "_batch_goal_rows", None)
        if cached is not None and cached[0] is references:
            return cached[1]
        objects, index = distinct_references(self, references)
        for reference in objects:
            if not isinstance(reference, Goal):
                raise TypeError(f"{self.name} needs a Goal reference, got {type(reference).__name__}")
        goal = per_run([(r.x, r.y, r.theta, math.cos(r.theta), math.sin(r.theta)) for r in objects], index)
        self._batch_goal_rows = (references, goal)
        return goal

    def batch_reset(self, rows: np.ndarray) -> None:
        """:meth:`reset` for the runs of boolean mask ``rows`` (their gain is sampled afresh)."""
        st = getattr(self, "_batch", None)
        if st is not None:
            st["none"] = st["none"] | rows


STRATEGY = NonsmoothTimeVarying
