"""Sampled paths: geometry and projection (pure), on which path coordinates (Sect. 2.3) are taken.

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
from typing import NamedTuple, Sequence

import numpy as np

from car_common.frames import wrap_angle


class PathProjection(NamedTuple):
    """The point of a path nearest to a position (:meth:`SampledPath.project`)."""

    s: float        #: arc length of the projection, m
    d: float        #: signed distance of the position to it, m (left of the tangent positive)
    theta_t: float  #: tangent angle of the path there, rad (theta_p = theta - theta_t)
    c: float        #: curvature c(s), 1/m
    dc: float       #: c'(s), 1/m^2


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
            theta_end = theta[-1] + wrap_angle(float(theta[0]) - float(theta[-1]))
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
        c0, c1, dc0, dc1, ddc0, ddc1 = (self.c[i], self.c[i + 1], self.dc[i], self.dc[i + 1],
                                        self.ddc[i], self.ddc[i + 1])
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
                ) -> PathProjection:
        """Nearest point of the path to (x, y), see :meth:`locate`: its arc length ``s``, the signed
        distance ``d``, the path's tangent angle ``theta_t`` there (not theta_p, the car's heading
        relative to it: ``theta_p = theta - theta_t``, see
        :func:`car_control.reference.path_coordinates.to_path_coordinates`), the curvature ``c``
        and its derivative ``dc``."""
        s, d, theta_t, c, dc, _ = self.locate(x, y, hint_s, search_radius)
        return PathProjection(s, d, theta_t, c, dc)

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

