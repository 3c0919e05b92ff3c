"""Path coordinates of the car-like robot and their chained form: Sect. 2.3, eqs. (11)-(15) (pure).

Path coordinates ``q_p = (s, d, theta_p, phi)``: ``s`` is the arc length of the point of the path
nearest to the rear-axle midpoint, ``d`` the signed distance to it (positive to the left of the
path tangent), ``theta_p = theta - theta_t`` the heading relative to the path tangent angle
``theta_t(s)``, ``c(s) = d theta_t / ds`` (11) the curvature. Kinematics (14)::

    s'       = cos(theta_p) / (1 - d c) v1
    d'       = sin(theta_p) v1
    theta_p' = (tan(phi)/l - c cos(theta_p)/(1 - d c)) v1
    phi'     = v2

Chained form (15), with ``e = 1 - d c``, ``c' = dc/ds``::

    x1 = s
    x2 = -c' d tan(theta_p) - c e (1 + sin^2 theta_p)/cos^2 theta_p + e^2 tan(phi)/(l cos^3 theta_p)
    x3 = e tan(theta_p)
    x4 = d
    v1 = e / cos(theta_p) u1,   v2 = alpha2 (u2 - alpha1 u1)
    alpha1 = dx2/ds + dx2/dd e tan(theta_p) + dx2/dtheta_p (tan(phi) e/(l cos theta_p) - c)
    alpha2 = l cos^3(theta_p) cos^2(phi) / e^2

The partial derivatives of x2 are analytic (see :func:`x2_partials`); dx2/ds needs ``c''``.
Singularities: ``e = 1 - d c = 0`` (the car at the centre of curvature) and ``cos theta_p = 0``
(car perpendicular to the path). :func:`path_chained` and :func:`path_chained_inputs` clamp both
away from zero (``min_margin``) and report the clamp, so they never return non-finite numbers.

Sampled paths (:class:`SampledPath`). Estimation method, from samples ``(x_i, y_i)``:

1. chord-length parameter ``sigma_i``;
2. at every sample, a weighted (tricube) least-squares polynomial of degree 4 in ``sigma`` is fitted
   to x and to y over the ``half_window`` neighbours on each side (the window slides to stay inside
   an open path; it wraps on a closed one). The fitted value and derivatives at the sample give a
   smoothed position, the tangent angle and the curvature ``c = (x'y'' - y'x'')/|r'|^3``; the arc
   length is the trapezoidal integral of the fitted speed ``|r'|`` over ``sigma``;
3. ``c'(s)`` and ``c''(s)`` come from a second local fit (degree 3, same window) of ``c`` against ``s``.

Between samples, position is a cubic Hermite interpolant in ``s`` (unit tangents as slopes), the
tangent angle a Hermite interpolant with slope ``c``, ``c`` one with slope ``c'``, ``c'`` one with
slope ``c''``, and ``c''`` is linear. Accuracy measured in ``test/test_path.py`` (noise-free
samples, printed by the tests): circle R = 5 m sampled every 0.05 m: |c error| 2.6e-9 1/m,
|c'| 1.1e-12 1/m^2, radial position error 1.3e-10 m; sinusoid y = sin x, x in [0, 10] sampled every
0.02 m in x: |c error| 1.0e-5 1/m and |c' error| 1.5e-4 1/m^2 more than 0.3 m from the ends, 2.1e-4
and 5.7e-3 at the ends (one-sided windows). Noisy samples need a larger ``half_window``: with 1 mm
Gaussian noise on that circle, ``half_window=30`` gives |c error| 5e-3 1/m and |c'| 8e-3 1/m^2.

Ends of an open path: beyond them the path is extended by its end tangent lines (c = 0 there) and
``s`` leaves [0, L]; :meth:`SampledPath.project` reports that via ``s``. A closed path (first and
last samples within half a spacing, or ``closed=True``) wraps ``s`` modulo its length.

Cusps (the direction of travel reverses: consecutive chords at more than 90 degrees): a
:class:`SampledPath` is one smooth segment and refuses a cusp. :class:`PathSequence` splits the
samples at cusps into segments, each kept in the sample (travel) order. On the segment after a cusp
the tangent has turned by pi while the car's heading has not, so ``theta_p`` is near pi there; the
chained form (15) is regular at ``theta_p = pi`` (``cos = -1``) and ``u1 > 0`` (progress in sample
order) then gives ``v1 = e u1 / cos(theta_p) < 0``: the car reverses. A follower therefore only has
to switch segment when ``s`` reaches the end of the current one (:meth:`PathSequence.advance`).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

#: Smallest |1 - d c| and |cos theta_p| used by the chained transformation (guard).
DEFAULT_MIN_MARGIN = 1e-3


# --------------------------------------------------------------------------- chained form (15)
@dataclass(frozen=True)
class PathCoordinates:
    """A configuration in path coordinates (14) plus the curvature where it projects."""

    s: float        # arc length of the projection, m
    d: float        # signed distance, m (left of the tangent positive)
    theta_p: float  # heading relative to the path tangent, rad, in [-pi, pi)
    phi: float      # steering angle, rad
    c: float        # curvature c(s), 1/m
    dc: float       # c'(s), 1/m^2
    ddc: float      # c''(s), 1/m^3


@dataclass(frozen=True)
class PathChained:
    """Chained coordinates (15) of a path configuration and the guards applied."""

    x1: float
    x2: float
    x3: float
    x4: float
    guard: str = ""  # "" or a space-separated list: curvature_centre, perpendicular


def _guarded(value: float, margin: float) -> tuple[float, bool]:
    """``value`` pushed away from 0 to at least ``margin`` in magnitude (sign kept, 0 -> +)."""
    if abs(value) >= margin:
        return value, False
    return (margin if value >= 0.0 else -margin), True


def _margins(d: float, theta_p: float, c: float, min_margin: float) -> tuple[float, float, str]:
    e, bad_e = _guarded(1.0 - d * c, min_margin)
    cp, bad_c = _guarded(math.cos(theta_p), min_margin)
    guard = " ".join(n for n, b in (("curvature_centre", bad_e), ("perpendicular", bad_c)) if b)
    return e, cp, guard


def path_chained(s: float, d: float, theta_p: float, phi: float, c: float, dc: float, ddc: float,
                 wheelbase: float, min_margin: float = DEFAULT_MIN_MARGIN) -> PathChained:
    """Eq. (15): (x1, x2, x3, x4) of the path configuration. ``ddc`` is unused (kept for symmetry)."""
    del ddc
    e, cp, guard = _margins(d, theta_p, c, min_margin)
    sp = math.sin(theta_p)
    tp = sp / cp
    x2 = -dc * d * tp - c * e * (1.0 + sp * sp) / (cp * cp) + e * e * math.tan(phi) / (wheelbase * cp * cp * cp)
    return PathChained(s, x2, e * tp, d, guard)


def x2_partials(d: float, theta_p: float, phi: float, c: float, dc: float, ddc: float, wheelbase: float,
                min_margin: float = DEFAULT_MIN_MARGIN) -> tuple[float, float, float, float]:
    """Analytic partial derivatives of x2 in (15): (dx2/ds, dx2/dd, dx2/dtheta_p, dx2/dphi).

    With e = 1 - d c, T = tan theta_p, Q = (1 + sin^2)/cos^2 = 1/cos^2 + T^2, P = tan phi/(l cos^3),
    x2 = -c' d T - c e Q + e^2 P, de/ds = -d c', de/dd = -c, dQ/dtheta_p = 4 sin/cos^3,
    dP/dtheta_p = 3 tan phi sin/(l cos^4)::

        dx2/ds       = -c'' d T - c' e Q + c c' d Q - 2 e d c' P
        dx2/dd       = -c' T + c^2 Q - 2 c e P
        dx2/dtheta_p = -c' d / cos^2 - 4 c e sin/cos^3 + 3 e^2 tan phi sin/(l cos^4)
        dx2/dphi     = e^2 / (l cos^3 theta_p cos^2 phi)
    """
    e, cp, _ = _margins(d, theta_p, c, min_margin)
    sp = math.sin(theta_p)
    tp = sp / cp
    q = (1.0 + sp * sp) / (cp * cp)
    tphi = math.tan(phi)
    p = tphi / (wheelbase * cp * cp * cp)
    d_s = -ddc * d * tp - dc * e * q + c * dc * d * q - 2.0 * e * d * dc * p
    d_d = -dc * tp + c * c * q - 2.0 * c * e * p
    d_th = (-dc * d / (cp * cp) - 4.0 * c * e * sp / (cp * cp * cp)
            + 3.0 * e * e * tphi * sp / (wheelbase * cp * cp * cp * cp))
    cphi = math.cos(phi)
    d_phi = e * e / (wheelbase * cp * cp * cp * cphi * cphi) if cphi != 0.0 else math.inf
    return d_s, d_d, d_th, d_phi


def path_alphas(d: float, theta_p: float, phi: float, c: float, dc: float, ddc: float, wheelbase: float,
                min_margin: float = DEFAULT_MIN_MARGIN) -> tuple[float, float, str]:
    """(alpha1, alpha2, guard) of the input transformation of (15)."""
    e, cp, guard = _margins(d, theta_p, c, min_margin)
    d_s, d_d, d_th, _ = x2_partials(d, theta_p, phi, c, dc, ddc, wheelbase, min_margin)
    tp = math.sin(theta_p) / cp
    alpha1 = d_s + d_d * e * tp + d_th * (math.tan(phi) * e / (wheelbase * cp) - c)
    cphi = math.cos(phi)
    alpha2 = wheelbase * cp * cp * cp * cphi * cphi / (e * e)
    return alpha1, alpha2, guard


def path_chained_inputs(u1: float, u2: float, d: float, theta_p: float, phi: float, c: float, dc: float,
                        ddc: float, wheelbase: float, min_margin: float = DEFAULT_MIN_MARGIN
                        ) -> tuple[float, float, str]:
    """Chained inputs -> car inputs for (15): v1 = e/cos(theta_p) u1, v2 = alpha2 (u2 - alpha1 u1).

    Returns (v1 m/s, v2 rad/s, guard); the guard is non-empty when 1 - d c or cos(theta_p) was clamped.
    """
    e, cp, guard = _margins(d, theta_p, c, min_margin)
    alpha1, alpha2, _ = path_alphas(d, theta_p, phi, c, dc, ddc, wheelbase, min_margin)
    return e / cp * u1, alpha2 * (u2 - alpha1 * u1), guard


def path_kinematics(d: float, theta_p: float, phi: float, c: float, v1: float, v2: float, wheelbase: float
                    ) -> tuple[float, float, float, float]:
    """Eq. (14): (s', d', theta_p', phi') for car inputs v1, v2 (unguarded)."""
    e = 1.0 - d * c
    ct = math.cos(theta_p)
    return (ct / e * v1, math.sin(theta_p) * v1, (math.tan(phi) / wheelbase - c * ct / e) * v1, v2)


# --------------------------------------------------------------------------- sampled paths
def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _local_fit_derivatives(t: np.ndarray, values: np.ndarray, degree: int, half_window: int, closed: bool,
                           period: float) -> np.ndarray:
    """Derivatives 0..degree at every t_i of weighted local polynomial fits (tricube weights).

    ``values`` has shape (N, m); returns shape (N, degree + 1, m).
    """
    n = len(t)
    width = 2 * half_window + 1
    if not closed and n < degree + 2:
        raise ValueError(f"path needs at least {degree + 2} distinct samples, got {n}")
    out = np.empty((n, degree + 1, values.shape[1]))
    factorials = np.array([math.factorial(k) for k in range(degree + 1)], dtype=float)
    for i in range(n):
        if closed:
            idx = np.arange(i - half_window, i + half_window + 1)
            tt = t[idx % n] + period * np.floor_divide(idx, n) - t[i]
            vv = values[idx % n]
        else:
            lo = max(0, min(i - half_window, n - width))
            hi = min(n, lo + width)
            tt = t[lo:hi] - t[i]
            vv = values[lo:hi]
        bandwidth = 1.0001 * np.max(np.abs(tt)) + 1e-12
        w = (1.0 - (np.abs(tt) / bandwidth) ** 3) ** 3
        scale = bandwidth
        a = np.vander(tt / scale, degree + 1, increasing=True) * np.sqrt(w)[:, None]
        coef, *_ = np.linalg.lstsq(a, vv * np.sqrt(w)[:, None], rcond=None)
        out[i] = coef * factorials[:, None] / (scale ** np.arange(degree + 1))[:, None]
    return out


def find_cusps(xs: Sequence[float], ys: Sequence[float]) -> list[int]:
    """Indices of samples where the direction of travel reverses (chords at more than 90 degrees)."""
    pts = _dedupe(xs, ys)
    chords = np.diff(pts, axis=0)
    dots = np.einsum("ij,ij->i", chords[:-1], chords[1:])
    return [int(i) + 1 for i in np.nonzero(dots < 0.0)[0]]


def _dedupe(xs: Sequence[float], ys: Sequence[float]) -> np.ndarray:
    pts = np.column_stack([np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)])
    if pts.ndim != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
        raise ValueError("path samples must be at least 2 finite (x, y) points")
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.any(np.diff(pts, axis=0) != 0.0, axis=1)
    return pts[keep]


class SampledPath:
    """A smooth path (one segment, no cusp) through samples; see the module docstring for the method."""

    def __init__(self, s: Sequence[float], x: Sequence[float], y: Sequence[float], theta: Sequence[float],
                 c: Sequence[float], dc: Sequence[float], ddc: Sequence[float], closed: bool = False):
        arrays = [list(map(float, a)) for a in (s, x, y, theta, c, dc, ddc)]
        if len({len(a) for a in arrays}) != 1 or len(arrays[0]) < 2:
            raise ValueError("path node arrays must have equal length >= 2")
        self.s, self.x, self.y, self.theta, self.c, self.dc, self.ddc = arrays
        self.closed = bool(closed)
        self.length = self.s[-1] - self.s[0]
        if not self.length > 0 or any(b <= a for a, b in zip(self.s, self.s[1:])):
            raise ValueError("path arc length must increase strictly")
        self._s_np = np.asarray(self.s)
        self._xy_np = np.column_stack([self.x, self.y])

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_points(cls, xs: Sequence[float], ys: Sequence[float], half_window: int = 6,
                    closed: bool | None = None) -> "SampledPath":
        """Path through samples (x_i, y_i) in travel order; refuses a cusp (use :class:`PathSequence`)."""
        if half_window < 3:
            raise ValueError(f"half_window must be >= 3, got {half_window}")
        pts = _dedupe(xs, ys)
        cusps = find_cusps(pts[:, 0], pts[:, 1])
        if cusps:
            raise ValueError(f"path reverses direction (cusp) at sample(s) {cusps}; "
                             "build it with PathSequence.from_points, which splits it into segments")
        chords = np.hypot(*np.diff(pts, axis=0).T)
        spacing = float(np.median(chords))
        if closed is None:
            closed = len(pts) > 4 and float(np.hypot(*(pts[-1] - pts[0]))) < 0.5 * spacing
        if closed:
            pts = pts[:-1] if float(np.hypot(*(pts[-1] - pts[0]))) < 0.5 * spacing else pts
            chords = np.hypot(*np.diff(np.vstack([pts, pts[:1]]), axis=0).T)
        n = len(pts)
        if closed and n < 2 * half_window + 2:
            raise ValueError(f"closed path needs at least {2 * half_window + 2} samples, got {n}")
        if not closed:
            half_window = min(half_window, max(3, (n - 1) // 2))
        sigma = np.concatenate([[0.0], np.cumsum(chords[: n - 1])])
        period = float(np.sum(chords)) if closed else 0.0
        fit = _local_fit_derivatives(sigma, pts, 4, half_window, closed, period)
        pos, d1, d2 = fit[:, 0, :], fit[:, 1, :], fit[:, 2, :]
        speed = np.hypot(d1[:, 0], d1[:, 1])
        theta = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
        curv = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed ** 3
        if closed:
            gaps = np.diff(np.concatenate([sigma, [period]]))
            speeds = np.concatenate([speed, speed[:1]])
            s = np.concatenate([[0.0], np.cumsum(0.5 * gaps * (speeds[:-1] + speeds[1:]))])
            length = float(s[-1])
            s_nodes = s[:-1]
        else:
            s_nodes = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(sigma) * (speed[:-1] + speed[1:]))])
            length = float(s_nodes[-1])
        cfit = _local_fit_derivatives(s_nodes, curv[:, None], 3, half_window, closed, length)
        dc, ddc = cfit[:, 1, 0], cfit[:, 2, 0]
        if closed:  # repeat the first node at s = L (theta advanced by the total turning)
            theta_end = theta[-1] + _wrap(float(theta[0]) - float(theta[-1]))
            args = (np.append(s_nodes, length), np.append(pos[:, 0], pos[0, 0]), np.append(pos[:, 1], pos[0, 1]),
                    np.append(theta, theta_end), np.append(curv, curv[0]),
                    np.append(dc, dc[0]), np.append(ddc, ddc[0]))
        else:
            args = (s_nodes, pos[:, 0], pos[:, 1], theta, curv, dc, ddc)
        return cls(*args, closed=bool(closed))

    @classmethod
    def from_function(cls, point, s_max: float, ds: float = 0.02, closed: bool = False) -> "SampledPath":
        """Convenience: sample ``point(s) -> (x, y)`` for s in [0, s_max] every ``ds`` and fit."""
        n = max(8, int(math.ceil(s_max / ds)) + 1)
        ss = np.linspace(0.0, s_max, n)
        xy = [point(float(v)) for v in ss]
        return cls.from_points([p[0] for p in xy], [p[1] for p in xy], closed=closed)

    # ------------------------------------------------------------------ evaluation
    def _segment(self, s: float) -> int:
        i = bisect.bisect_right(self.s, s) - 1
        return min(max(i, 0), len(self.s) - 2)

    def _normalise(self, s: float) -> float:
        if self.closed:
            return self.s[0] + (s - self.s[0]) % self.length
        return s

    def evaluate(self, s: float) -> tuple[float, float, float, float, float, float]:
        """(x, y, theta_t, c, c', c'') at arc length ``s``; straight extension beyond open ends."""
        s = self._normalise(s)
        if not self.closed and (s < self.s[0] or s > self.s[-1]):
            j = 0 if s < self.s[0] else -1
            th = self.theta[j]
            ds = s - self.s[j]
            return (self.x[j] + ds * math.cos(th), self.y[j] + ds * math.sin(th), th, 0.0, 0.0, 0.0)
        i = self._segment(s)
        h = self.s[i + 1] - self.s[i]
        t = (s - self.s[i]) / h
        t2, t3 = t * t, t * t * t
        h00, h10, h01, h11 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + t, -2 * t3 + 3 * t2, t3 - t2
        th0, th1 = self.theta[i], self.theta[i + 1]
        x = h00 * self.x[i] + h10 * h * math.cos(th0) + h01 * self.x[i + 1] + h11 * h * math.cos(th1)
        y = h00 * self.y[i] + h10 * h * math.sin(th0) + h01 * self.y[i + 1] + h11 * h * math.sin(th1)
        c0, c1, dc0, dc1, ddc0, ddc1 = self.c[i], self.c[i + 1], self.dc[i], self.dc[i + 1], self.ddc[i], self.ddc[i + 1]
        theta = h00 * th0 + h10 * h * c0 + h01 * th1 + h11 * h * c1
        c = h00 * c0 + h10 * h * dc0 + h01 * c1 + h11 * h * dc1
        dc = h00 * dc0 + h10 * h * ddc0 + h01 * dc1 + h11 * h * ddc1
        ddc = (1.0 - t) * ddc0 + t * ddc1
        return x, y, theta, c, dc, ddc

    def _nearest_node(self, x: float, y: float, lo: int, hi: int) -> int:
        if hi - lo > 64:
            seg = self._xy_np[lo:hi]
            return lo + int(np.argmin((seg[:, 0] - x) ** 2 + (seg[:, 1] - y) ** 2))
        best, best_i = math.inf, lo
        xs, ys = self.x, self.y
        for i in range(lo, hi):
            dd = (xs[i] - x) ** 2 + (ys[i] - y) ** 2
            if dd < best:
                best, best_i = dd, i
        return best_i

    def project(self, x: float, y: float, hint_s: float | None = None, search_radius: float = 1.0
                ) -> tuple[float, float, float, float, float]:
        """Nearest point of the path to (x, y): (s, d, theta_t, c, c'); see :meth:`locate`.

        Note the third value is the path tangent angle theta_t(s) (theta_p = theta - theta_t).
        """
        s, d, theta_t, c, dc, _ = self.locate(x, y, hint_s, search_radius)
        return s, d, theta_t, c, dc

    def locate(self, x: float, y: float, hint_s: float | None = None, search_radius: float = 1.0
               ) -> tuple[float, float, float, float, float, float]:
        """(s, d, theta_t, c, c', c'') of the projection of (x, y).

        Without ``hint_s``: nearest sample over the whole path. With it: nearest sample among those
        within ``search_radius`` (m of arc length) of the hint, so a follower stays on its branch of a
        self-approaching path. Then Newton on g(s) = (P - p(s)).t(s), whose derivative is
        -(1 - d c): the step is g/(1 - d c), guarded near the centre of curvature.
        """
        n = len(self.s)
        if hint_s is None or not math.isfinite(hint_s):
            i = self._nearest_node(x, y, 0, n)
        else:
            hs = self._normalise(hint_s)
            if not self.closed:
                hs = min(max(hs, self.s[0]), self.s[-1])
            lo = bisect.bisect_left(self.s, hs - search_radius)
            hi = bisect.bisect_right(self.s, hs + search_radius)
            lo, hi = max(0, lo - 1), min(n, hi + 1)
            i = self._nearest_node(x, y, lo, hi)
            if self.closed:  # window may wrap around s = 0 / L
                if hs - search_radius < self.s[0]:
                    j = self._nearest_node(x, y, bisect.bisect_left(self.s, hs - search_radius + self.length), n)
                    i = j if self._dist2(x, y, j) < self._dist2(x, y, i) else i
                if hs + search_radius > self.s[-1]:
                    j = self._nearest_node(x, y, 0, bisect.bisect_right(self.s, hs + search_radius - self.length))
                    i = j if self._dist2(x, y, j) < self._dist2(x, y, i) else i
        s = self.s[i]
        if self.closed:
            h_prev = self.s[i] - self.s[i - 1] if i > 0 else self.s[-1] - self.s[-2]
            h_next = self.s[i + 1] - self.s[i] if i < n - 1 else self.s[1] - self.s[0]
            lo_s, hi_s = s - h_prev, s + h_next
        else:
            lo_s = self.s[i - 1] if i > 0 else -math.inf
            hi_s = self.s[i + 1] if i < n - 1 else math.inf
        for _ in range(8):
            px, py, th, c, dc, ddc = self.evaluate(s)
            ct, st = math.cos(th), math.sin(th)
            g = (x - px) * ct + (y - py) * st
            d = -(x - px) * st + (y - py) * ct
            e = 1.0 - d * c
            e = e if abs(e) > 0.1 else math.copysign(0.1, e) if e != 0 else 0.1
            step = g / e
            s_new = min(max(s + step, lo_s), hi_s)
            if abs(s_new - s) < 1e-12:
                s = s_new
                break
            s = s_new
        px, py, th, c, dc, ddc = self.evaluate(s)
        d = -(x - px) * math.sin(th) + (y - py) * math.cos(th)
        return self._normalise(s), d, th, c, dc, ddc

    def _dist2(self, x: float, y: float, i: int) -> float:
        return (self.x[i] - x) ** 2 + (self.y[i] - y) ** 2

    def at_end(self, s: float, direction: float) -> bool:
        """True when an open path's ``s`` has passed its end in the travel ``direction`` (sign of u1)."""
        if self.closed:
            return False
        return s >= self.s[-1] if direction >= 0 else s <= self.s[0]


class PathSequence:
    """A path with cusps: smooth :class:`SampledPath` segments in travel order (see module docstring)."""

    def __init__(self, segments: Sequence[SampledPath]):
        if not segments:
            raise ValueError("a path sequence needs at least one segment")
        self.segments = list(segments)

    @classmethod
    def from_points(cls, xs: Sequence[float], ys: Sequence[float], half_window: int = 6) -> "PathSequence":
        """Split the samples at cusps (the cusp sample ends one segment and starts the next)."""
        pts = _dedupe(xs, ys)
        cuts = [0] + find_cusps(pts[:, 0], pts[:, 1]) + [len(pts) - 1]
        segments = [SampledPath.from_points(pts[a:b + 1, 0], pts[a:b + 1, 1], half_window, closed=False)
                    for a, b in zip(cuts, cuts[1:])]
        return cls(segments)

    def advance(self, index: int, s: float, direction: float) -> int:
        """The segment to follow next: ``index + 1`` once ``s`` passes the end of segment ``index``
        in the travel ``direction`` (sign of u1; -1 goes back through earlier segments)."""
        seg = self.segments[index]
        if direction >= 0 and seg.at_end(s, 1.0) and index + 1 < len(self.segments):
            return index + 1
        if direction < 0 and seg.at_end(s, -1.0) and index > 0:
            return index - 1
        return index


def to_path_coordinates(state: Sequence[float], path: SampledPath, hint_s: float | None = None
                        ) -> PathCoordinates:
    """Path coordinates (s, d, theta_p, phi) of a car state (x, y, theta, phi) plus c, c', c''."""
    x, y, theta, phi = state
    s, d, theta_t, c, dc, ddc = path.locate(x, y, hint_s)
    return PathCoordinates(s, d, _wrap(theta - theta_t), phi, c, dc, ddc)


class PathTracker:
    """Follows a :class:`SampledPath` or :class:`PathSequence` step by step for a strategy.

    Keeps the previous ``s`` as the projection hint (local search) and, on a path sequence, the active
    segment, switching when ``s`` passes its end in the travel direction (sign of u1). A different
    path object resets it.
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._path: object | None = None
        self.segment = 0
        self.hint_s: float | None = None

    def coordinates(self, state: Sequence[float], path: "SampledPath | PathSequence", direction: float
                    ) -> PathCoordinates:
        if path is not self._path:
            self.reset()
            self._path = path
        if isinstance(path, PathSequence):
            seg = path.segments[self.segment]
            pc = to_path_coordinates(state, seg, self.hint_s)
            nxt = path.advance(self.segment, pc.s, direction)
            if nxt != self.segment:
                self.segment = nxt
                seg = path.segments[nxt]
                pc = to_path_coordinates(state, seg, seg.s[0] if direction >= 0 else seg.s[-1])
        elif isinstance(path, SampledPath):
            pc = to_path_coordinates(state, path, self.hint_s)
        else:
            raise TypeError(f"path reference must be a SampledPath or PathSequence, got {type(path).__name__}")
        self.hint_s = pc.s
        return pc
