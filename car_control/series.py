"""Truncated power series in one variable (pure): the arithmetic of the N-trailer chained form.

A :class:`Series` holds the Taylor coefficients ``c_0 .. c_{M-1}`` of a function
``f(t) = sum_k c_k t^k + O(t^M)`` about ``t = 0``. Every operation returns the coefficients that are
exact to the shorter operand's order (the truncation never spoils a kept coefficient):

- ``+ - *`` and ``/`` (Cauchy product; division by the recurrence
  ``q_k = (a_k - sum_{j=1..k} b_j q_{k-j}) / b_0``, needs ``b_0 != 0``);
- :meth:`Series.derivative` (one order fewer), :meth:`Series.integral` (one more, given ``f(0)``);
- :func:`sin_cos` (``s' = c a'``, ``c' = -s a'``), :func:`sqrt` (``r^2 = a``), :func:`atan2`
  (``atan2(y0, x0) + integral (x y' - y x') / (x^2 + y^2)``).

Used by :mod:`car_control.trailer_chained` (Lie derivatives along the flow of ``g1`` as derivatives in
``t``) and :mod:`car_control.reference.trailer_flat` (the trailers' headings and axles from the last
axle's trajectory). Scalars (plain numbers) mix with series as constant series.
"""
from __future__ import annotations

import math
from typing import Iterable, Sequence, Union

Number = Union[int, float]


class Series:
    """Taylor coefficients ``c_0..c_{M-1}`` (``M = len(self)``) of a function of ``t`` about 0."""

    __slots__ = ("c",)

    def __init__(self, coefficients: Iterable[float]):
        self.c: list[float] = [float(v) for v in coefficients]
        if not self.c:
            raise ValueError("a series needs at least one coefficient")

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def constant(cls, value: float, order: int) -> "Series":
        """``value + 0 t + ...`` with ``order`` coefficients."""
        return cls([value] + [0.0] * (order - 1))

    @classmethod
    def linear(cls, value: float, slope: float, order: int) -> "Series":
        """``value + slope t`` with ``order`` coefficients (``order >= 2``)."""
        return cls([value, slope] + [0.0] * (order - 2))

    @classmethod
    def from_derivatives(cls, derivatives: Sequence[float]) -> "Series":
        """The series whose k-th derivative at 0 is ``derivatives[k]`` (``c_k = f^(k)(0) / k!``)."""
        return cls([d / math.factorial(k) for k, d in enumerate(derivatives)])

    def __len__(self) -> int:
        return len(self.c)

    def __repr__(self) -> str:
        return f"Series({self.c!r})"

    def __getitem__(self, k: int) -> float:
        return self.c[k]

    def truncated(self, order: int) -> "Series":
        """The first ``order`` coefficients."""
        return Series(self.c[:order])

    def derivative_at_zero(self, k: int) -> float:
        """``f^(k)(0) = k! c_k``."""
        return math.factorial(k) * self.c[k]

    def derivatives(self) -> list[float]:
        """``[f(0), f'(0), ..., f^(M-1)(0)]``."""
        return [math.factorial(k) * v for k, v in enumerate(self.c)]

    def __call__(self, t: float) -> float:
        """The truncated polynomial at ``t`` (Horner)."""
        acc = 0.0
        for v in reversed(self.c):
            acc = acc * t + v
        return acc

    # -- arithmetic -----------------------------------------------------------------------------
    def _coerce(self, other: "Series | Number") -> "Series":
        if isinstance(other, Series):
            return other
        return Series.constant(float(other), len(self.c))

    def __add__(self, other: "Series | Number") -> "Series":
        o = self._coerce(other)
        return Series([a + b for a, b in zip(self.c, o.c)])

    __radd__ = __add__

    def __sub__(self, other: "Series | Number") -> "Series":
        o = self._coerce(other)
        return Series([a - b for a, b in zip(self.c, o.c)])

    def __rsub__(self, other: "Series | Number") -> "Series":
        return self._coerce(other) - self

    def __neg__(self) -> "Series":
        return Series([-a for a in self.c])

    def __mul__(self, other: "Series | Number") -> "Series":
        if not isinstance(other, Series):
            k = float(other)
            return Series([a * k for a in self.c])
        a, b = self.c, other.c
        m = min(len(a), len(b))
        return Series([sum(a[j] * b[k - j] for j in range(k + 1)) for k in range(m)])

    __rmul__ = __mul__

    def __truediv__(self, other: "Series | Number") -> "Series":
        if not isinstance(other, Series):
            k = float(other)
            return Series([a / k for a in self.c])
        a, b = self.c, other.c
        if b[0] == 0.0:
            raise ZeroDivisionError("series division by a series with zero constant term")
        m = min(len(a), len(b))
        q: list[float] = []
        for k in range(m):
            acc = a[k]
            for j in range(1, k + 1):
                acc -= b[j] * q[k - j]
            q.append(acc / b[0])
        return Series(q)

    def __rtruediv__(self, other: Number) -> "Series":
        return Series.constant(float(other), len(self.c)) / self

    def derivative(self) -> "Series":
        """``f'``: ``(k+1) c_{k+1}``, one coefficient fewer (at least one kept: ``[0]`` for a constant)."""
        if len(self.c) == 1:
            return Series([0.0])
        return Series([(k + 1) * self.c[k + 1] for k in range(len(self.c) - 1)])

    def integral(self, value_at_zero: float) -> "Series":
        """``value_at_zero + int_0^t f``: one coefficient more."""
        return Series([value_at_zero] + [v / (k + 1) for k, v in enumerate(self.c)])


def sin_cos(a: Series) -> tuple[Series, Series]:
    """``(sin a, cos a)`` by ``k s_k = sum_{j=1..k} j a_j c_{k-j}``, ``k c_k = -sum j a_j s_{k-j}``."""
    m = len(a)
    s = [math.sin(a.c[0])]
    c = [math.cos(a.c[0])]
    for k in range(1, m):
        sk = 0.0
        ck = 0.0
        for j in range(1, k + 1):
            ja = j * a.c[j]
            sk += ja * c[k - j]
            ck -= ja * s[k - j]
        s.append(sk / k)
        c.append(ck / k)
    return Series(s), Series(c)


def sqrt(a: Series) -> Series:
    """``sqrt(a)`` (``a_0 > 0``): ``r_0 = sqrt(a_0)``, ``r_k = (a_k - sum_{j=1..k-1} r_j r_{k-j}) / (2 r_0)``."""
    if not a.c[0] > 0.0:
        raise ValueError(f"series sqrt needs a positive constant term, got {a.c[0]!r}")
    r = [math.sqrt(a.c[0])]
    for k in range(1, len(a)):
        acc = a.c[k]
        for j in range(1, k):
            acc -= r[j] * r[k - j]
        r.append(acc / (2.0 * r[0]))
    return Series(r)


def atan2(y: Series, x: Series, near: float | None = None) -> Series:
    """The angle of ``(x, y)``: ``atan2(y_0, x_0) + int_0^t (x y' - y x') / (x^2 + y^2)``.

    ``near``: the constant term is taken within pi of it (unwrapped), else in (-pi, pi].
    """
    m = min(len(x), len(y))
    x, y = x.truncated(m), y.truncated(m)
    a0 = math.atan2(y.c[0], x.c[0])
    if near is not None:
        a0 += 2.0 * math.pi * round((near - a0) / (2.0 * math.pi))
    if m == 1:
        return Series([a0])
    xs, ys = x.truncated(m - 1), y.truncated(m - 1)
    rate = (xs * y.derivative() - ys * x.derivative()) / (xs * xs + ys * ys)
    return rate.integral(a0)


def atan(a: Series) -> Series:
    """``atan(a) = atan(a_0) + int_0^t a' / (1 + a^2)``."""
    if len(a) == 1:
        return Series([math.atan(a.c[0])])
    a_short = a.truncated(len(a) - 1)
    return (a.derivative() / (a_short * a_short + 1.0)).integral(math.atan(a.c[0]))
