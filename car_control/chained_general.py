"""The (2,n) chained form (7) and the dynamic feedback linearisation of Proposition 1 (pure).

Chained form (7): ``x1' = u1``, ``x2' = u2``, ``xi' = x_{i-1} u1`` (i = 3..n). Proposition 1: with
output ``z = (x1, xn)`` (45) and ``n - 2`` integrators on u1 (46)-(47) (``u1 = xi1``,
``xi_j' = xi_{j+1}``, ``xi_{n-2}' = u1_bar``), the output derivatives up to order ``n - 2`` are
functions of the extended state only (48), and (49)

    ``z^(n-1) = (0, g(xi, x)) + [[1, 0], [x_{n-1}, xi1^(n-2)]] (u1_bar, u2)``,

so the controller (50) ``u1_bar = r1``, ``u2 = (r2 - x_{n-1} r1 - g)/xi1^(n-2)`` gives two decoupled
chains of ``n - 1`` integrators, ``z^(n-1) = r``, singular only at ``xi1 = 0``.

:class:`ChainedOutputMap` builds the polynomials of ``x_n``'s derivatives symbolically (exact
integer coefficients) by repeated Lie differentiation along (48), so any n >= 3 works; for n = 4 it
reproduces (44) and (40): ``z2' = x3 xi1``, ``z2'' = x2 xi1^2 + x3 xi2``, ``g = 3 x2 xi1 xi2``.
"""
from __future__ import annotations

import math
from typing import Sequence

Monomial = tuple[int, ...]
Polynomial = dict[Monomial, int]


def chained_dynamics(x: Sequence[float], u1: float, u2: float) -> list[float]:
    """Eq. (7): the time derivative of the (2,n) chained state ``x = (x1, ..., xn)``."""
    n = len(x)
    if n < 2:
        raise ValueError(f"the chained state needs n >= 2 components, got {n}")
    out = [u1, u2]
    out.extend(x[i - 1] * u1 for i in range(2, n))
    return out


def integrate_chained(x: Sequence[float], u1: float, u2: float, duration: float, substeps: int = 4) -> list[float]:
    """Advance (7) by ``duration`` (s) with (u1, u2) held, using ``substeps`` RK4 steps."""
    h = duration / substeps
    q = list(x)
    for _ in range(substeps):
        k1 = chained_dynamics(q, u1, u2)
        k2 = chained_dynamics([a + 0.5 * h * b for a, b in zip(q, k1)], u1, u2)
        k3 = chained_dynamics([a + 0.5 * h * b for a, b in zip(q, k2)], u1, u2)
        k4 = chained_dynamics([a + h * b for a, b in zip(q, k3)], u1, u2)
        q = [a + h / 6.0 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(q, k1, k2, k3, k4)]
    return q


def repeated_pole_gains(order: int, pole: float) -> list[float]:
    """Gains ``[k_0, ..., k_{order-1}]`` placing all roots of
    ``s^order + k_{order-1} s^(order-1) + ... + k_0`` at ``-pole`` (binomial coefficients).
    For order 3, pole 5: ``[125, 75, 15]`` = (k_p, k_v, k_a) of the chapter's Fig. 9."""
    if order < 1 or not (math.isfinite(pole) and pole > 0):
        raise ValueError(f"order must be >= 1 and pole > 0, got {order!r}, {pole!r}")
    return [math.comb(order, j) * pole ** (order - j) for j in range(order)]


def tracking_input(desired: Sequence[float], actual: Sequence[float], gains: Sequence[float]) -> float:
    """Eq. (43) generalised: ``r = zd^(m) + sum_j k_j (zd^(j) - z^(j))``, ``m = len(gains)``;
    ``desired`` holds zd, zd', ..., zd^(m) and ``actual`` z, ..., z^(m-1)."""
    m = len(gains)
    r = desired[m]
    for j in range(m):
        r += gains[j] * (desired[j] - actual[j])
    return r


def advance_integrator_chain(xi: Sequence[float], top_input: float, dt: float) -> list[float]:
    """Exact solution of ``xi_j' = xi_{j+1}``, ``xi_last' = top_input`` over ``dt`` with the input
    held (zero-order hold): ``xi_j(dt) = sum_k xi_k dt^(k-j)/(k-j)! + top dt^(m-j)/(m-j)!``.
    For two states: ``xi1 += xi2 dt + r dt^2/2``, ``xi2 += r dt``."""
    m = len(xi)
    out = []
    for j in range(m):
        acc = 0.0
        power = 1.0
        for k in range(j, m):
            acc += xi[k] * power
            power *= dt / (k - j + 1)
        acc += top_input * power
        out.append(acc)
    return out


# --------------------------------------------------------------------------------------------
# Symbolic output derivatives of Proposition 1
# --------------------------------------------------------------------------------------------
def _add(p: Polynomial, mono: Monomial, coef: int) -> None:
    c = p.get(mono, 0) + coef
    if c:
        p[mono] = c
    else:
        p.pop(mono, None)


class ChainedOutputMap:
    """The output derivatives of Proposition 1 for the (2,n) chained form, n >= 3.

    Variables are ``x1..xn`` (indices 0..n-1) and ``xi1..xi_{n-2}`` (indices n..2n-3). After
    construction:

    - ``z2_derivatives[k]`` (k = 0..n-2): the polynomial of ``xn^(k)`` (48);
    - ``drift``: g in (49); ``u1_coefficient``: x_{n-1}; ``u2_coefficient``: xi1^(n-2).
    """

    def __init__(self, n: int):
        if not isinstance(n, int) or n < 3:
            raise ValueError(f"n must be an integer >= 3 for Proposition 1, got {n!r}")
        self.n = n
        self.m = n - 2  # compensator dimension
        nv = 2 * n - 2
        self._nv = nv
        p: Polynomial = {self._unit(n - 1): 1}  # x_n
        polys = [p]
        for _ in range(n - 2):
            p, b1, b2 = self._lie(p)
            if b1 or b2:
                raise AssertionError("an input appeared before order n-1")  # cannot happen for (7)
            polys.append(p)
        self.z2_derivatives = polys
        self.drift, self.u1_coefficient, self.u2_coefficient = self._lie(polys[-1])
        self._compiled = [self._compile(q) for q in polys]
        self._drift_c = self._compile(self.drift)
        self._b1_c = self._compile(self.u1_coefficient)
        self._b2_c = self._compile(self.u2_coefficient)

    def _unit(self, index: int) -> Monomial:
        e = [0] * self._nv
        e[index] = 1
        return tuple(e)

    def _lie(self, p: Polynomial) -> tuple[Polynomial, Polynomial, Polynomial]:
        """d/dt of ``p`` along (48): (drift part, coefficient of u1_bar, coefficient of u2)."""
        n = self.n
        xi1 = n
        drift: Polynomial = {}
        b1: Polynomial = {}
        b2: Polynomial = {}
        for mono, coef in p.items():
            for var, e in enumerate(mono):
                if e == 0:
                    continue
                d = list(mono)
                d[var] -= 1
                c = coef * e
                if var == 0:                      # x1' = xi1
                    d[xi1] += 1
                    _add(drift, tuple(d), c)
                elif var == 1:                    # x2' = u2
                    _add(b2, tuple(d), c)
                elif var < n:                     # x_i' = x_{i-1} xi1
                    d[var - 1] += 1
                    d[xi1] += 1
                    _add(drift, tuple(d), c)
                elif var < 2 * n - 3:             # xi_j' = xi_{j+1}
                    d[var + 1] += 1
                    _add(drift, tuple(d), c)
                else:                             # xi_{n-2}' = u1_bar
                    _add(b1, tuple(d), c)
        return drift, b1, b2

    @staticmethod
    def _compile(p: Polynomial) -> list[tuple[float, tuple[tuple[int, int], ...]]]:
        return [(float(c), tuple((i, e) for i, e in enumerate(mono) if e)) for mono, c in sorted(p.items())]

    @staticmethod
    def _eval(compiled, values: Sequence[float]) -> float:
        total = 0.0
        for coef, factors in compiled:
            term = coef
            for i, e in factors:
                term *= values[i] ** e if e > 1 else values[i]
            total += term
        return total

    def _values(self, x: Sequence[float], xi: Sequence[float]) -> list[float]:
        if len(x) != self.n or len(xi) != self.m:
            raise ValueError(f"expected {self.n} chained states and {self.m} compensator states, "
                             f"got {len(x)} and {len(xi)}")
        return list(x) + list(xi)

    def output_derivatives(self, x: Sequence[float], xi: Sequence[float]) -> tuple[list[float], list[float]]:
        """(z1, z1', ..., z1^(n-2)) = (x1, xi1, ..., xi_{n-2}) and (z2, ..., z2^(n-2)) (48)."""
        v = self._values(x, xi)
        return [x[0], *xi], [self._eval(c, v) for c in self._compiled]

    def decoupling(self, x: Sequence[float], xi: Sequence[float]) -> tuple[float, float, float]:
        """(g, x_{n-1}, xi1^(n-2)) of (49) at the given extended state."""
        v = self._values(x, xi)
        return self._eval(self._drift_c, v), self._eval(self._b1_c, v), self._eval(self._b2_c, v)

    def control(self, x: Sequence[float], xi: Sequence[float], r1: float, r2: float) -> tuple[float, float, float]:
        """Eq. (50): (u1, u2, u1_bar) = (xi1, (r2 - x_{n-1} r1 - g)/xi1^(n-2), r1). Singular at xi1 = 0."""
        g, b1, b2 = self.decoupling(x, xi)
        return xi[0], (r2 - b1 * r1 - g) / b2, r1

    def state_from_outputs(self, z1: Sequence[float], z2: Sequence[float]) -> tuple[list[float], list[float]]:
        """Inverse of the diffeomorphism of Proposition 1 (defined for xi1 != 0): the chained state
        and compensator state whose outputs have derivatives ``z1 = (z1, ..., z1^(n-2))`` and
        ``z2 = (z2, ..., z2^(n-2))``. Each ``z2^(k)`` is ``x_{n-k} xi1^k`` plus terms in
        ``x_{n-k+1}..x_{n-1}`` only, so the x's are solved for one after another."""
        n, m = self.n, self.m
        if len(z1) != m + 1 or len(z2) != m + 1:
            raise ValueError(f"need z1 and z2 with derivatives up to order {m}")
        xi = list(z1[1:])
        if xi[0] == 0.0:
            raise ValueError("the state is undefined at xi1 = 0 (u1 = 0)")
        x = [0.0] * n
        x[0] = z1[0]
        x[n - 1] = z2[0]
        for k in range(1, m + 1):
            idx = n - 1 - k
            x[idx] = 0.0
            rest = self._eval(self._compiled[k], x + xi)
            x[idx] = (z2[k] - rest) / xi[0] ** k
        return x, xi

    def chained_reference(self, z1: Sequence[float], z2: Sequence[float]) -> tuple[list[float], float, float]:
        """The chained reference (x_d, u_d1, u_d2) of a flat output ``(z1(t), z2(t))`` given with
        derivatives up to order n-1 (Sect. 3.1 generalised): ``x_d`` from :meth:`state_from_outputs`,
        ``u_d1 = z1'``, ``u_d2 = (z2^(n-1) - g - x_{n-1} z1^(n-1))/z1'^(n-2)``. For n = 4 this is
        ``x_d2 = N/xd'^3``, ``x_d3 = yd'/xd'``, ``u_d2 = (N' xd' - 3 N xd'')/xd'^4``."""
        m = self.m
        if len(z1) != m + 2 or len(z2) != m + 2:
            raise ValueError(f"need z1 and z2 with derivatives up to order {m + 1}")
        x, xi = self.state_from_outputs(z1[:m + 1], z2[:m + 1])
        g, b1, b2 = self.decoupling(x, xi)
        return x, z1[1], (z2[m + 1] - g - b1 * z1[m + 1]) / b2
