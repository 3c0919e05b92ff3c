"""Projection onto one :class:`~car_control.reference.path.SampledPath` for N positions at once (pure, numpy).

The elementwise twin of :meth:`SampledPath.locate` / :meth:`SampledPath.evaluate` and of
:class:`car_control.reference.path_coordinates.PathTracker` on a single smooth path: the same
nearest-node search (whole path without a hint, else within ``search_radius`` m of arc length of
it, wrapping on a closed path), the same guarded Newton iterations (at most 8, each run stopping
when its step is below 1e-12 m) and the same Hermite interpolation, in the same operation order,
so a batch law using it answers as the scalar law does (to numpy's last-bit differences from
libm, see :data:`car_tools.batch_run.EXACT_NUMPY_ENV`). A :class:`PathSequence` (cusps) is not
handled here: :class:`BatchPathTracker` refuses it (TypeError) and the batch runner then runs the
scalar law.
"""
from __future__ import annotations

import math

import numpy as np

from car_control.reference.path import SampledPath


class BatchPath:
    """The node arrays of one :class:`SampledPath`, as numpy, and its vectorised evaluation."""

    def __init__(self, path: SampledPath):
        self.path = path
        self.s = np.asarray(path.s)
        self.x = np.asarray(path.x)
        self.y = np.asarray(path.y)
        self.theta = np.asarray(path.theta)
        self.c = np.asarray(path.c)
        self.dc = np.asarray(path.dc)
        self.ddc = np.asarray(path.ddc)
        self.closed = path.closed
        self.length = path.length
        self.n = len(self.s)
        a, b = slice(0, -1), slice(1, None)   # the nodes i and i + 1 of each segment
        cos, sin = np.cos(self.theta), np.sin(self.theta)
        # Per segment: values (x, y, theta, c, c') and tangents (cos, sin, c, c', c'') of node i, then of
        # node i + 1, then s_i and h = s_{i+1} - s_i: the rows BatchPath.evaluate gathers.
        nodes = [self.x, self.y, self.theta, self.c, self.dc]
        slopes = [cos, sin, self.c, self.dc, self.ddc]
        # Newton's bracket around node i (SampledPath.locate): the gaps to its neighbours on a closed
        # path (wrapping at the ends), the neighbours' arc lengths on an open one (unbounded at the ends).
        S, n = self.s, self.n
        i = np.arange(n)
        self._h_prev = np.where(i > 0, S - S[np.maximum(i - 1, 0)], S[-1] - S[-2])
        self._h_next = np.where(i < n - 1, S[np.minimum(i + 1, n - 1)] - S, S[1] - S[0])
        self._lo_s = np.where(i > 0, S[np.maximum(i - 1, 0)], -math.inf)
        self._hi_s = np.where(i < n - 1, S[np.minimum(i + 1, n - 1)], math.inf)
        self._table = np.array([v[a] for v in nodes] + [v[a] for v in slopes] + [v[b] for v in nodes]
                               + [v[b] for v in slopes] + [self.s[a], self.s[b] - self.s[a]])

    def normalise(self, s: np.ndarray) -> np.ndarray:
        """:meth:`SampledPath._normalise`."""
        if self.closed:
            return self.s[0] + np.mod(s - self.s[0], self.length)
        return s

    def evaluate(self, s: np.ndarray, parts: int = 6) -> tuple[np.ndarray, ...]:
        """:meth:`SampledPath.evaluate`: (x, y, theta_t, c, c', c'') at arc lengths ``s``, or its first
        ``parts`` entries (2: the point, 4: with theta_t and c; the others are then not computed)."""
        s = self.normalise(s)
        S = self.s
        i = np.minimum(np.maximum(np.searchsorted(S, s, side="right") - 1, 0), self.n - 2)
        # One gather of the segment's node values; the Hermite sums of x, y, theta, c, c' as rows of one
        # [k, N] expression (elementwise the scalar formulas, same order).
        seg = self._table.take(i, axis=1)
        s0, h = seg[20], seg[21]
        t = (s - s0) / h
        t2 = t * t
        t3 = t2 * t                          # t * t * t, the same rounding
        three_t2 = 3 * t2
        h00, h10, h01, h11 = 2 * t3 - three_t2 + 1, t3 - 2 * t2 + t, -2 * t3 + three_t2, t3 - t2
        k = min(parts, 5)
        rows = h00 * seg[0:k] + h10 * h * seg[5:5 + k] + h01 * seg[10:10 + k] + h11 * h * seg[15:15 + k]
        got = list(rows)
        if parts > 5:
            got.append((1.0 - t) * seg[9] + t * seg[19])
        if not self.closed:
            out = (s < S[0]) | (s > S[-1])
            if out.any():
                j = np.where(s < S[0], 0, self.n - 1)
                th = self.theta[j]
                ds = s - S[j]
                got[0] = np.where(out, self.x[j] + ds * np.cos(th), got[0])
                got[1] = np.where(out, self.y[j] + ds * np.sin(th), got[1])
                if parts > 2:
                    got[2] = np.where(out, th, got[2])
                zero = np.zeros_like(s)
                for k in range(3, parts):
                    got[k] = np.where(out, zero, got[k])
        return tuple(got)

    def _dist2(self, x: np.ndarray, y: np.ndarray, i: np.ndarray) -> np.ndarray:
        return (self.x[i] - x) ** 2 + (self.y[i] - y) ** 2

    def _nearest(self, x: np.ndarray, y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Per run, the first node of least distance among nodes ``lo <= i < hi`` (lo < hi)."""
        width = int(np.max(hi - lo, initial=1))
        last = hi - 1
        # Positions past a run's window repeat its last node: argmin's first minimum is then still the
        # first node of least distance in the window (same answer as masking them out).
        idx = np.minimum(lo[:, None] + np.arange(width)[None, :], last[:, None])
        dx = self.x.take(idx)
        dx -= x[:, None]
        np.multiply(dx, dx, out=dx)
        dy = self.y.take(idx)
        dy -= y[:, None]
        np.multiply(dy, dy, out=dy)
        dx += dy
        return np.minimum(lo + np.argmin(dx, axis=1), last)

    def locate(self, x: np.ndarray, y: np.ndarray, hint_s: np.ndarray, search_radius: float = 1.0
               ) -> tuple[np.ndarray, ...]:
        """:meth:`SampledPath.locate` per run; ``hint_s`` NaN (or non-finite) means no hint."""
        n, S = self.n, self.s
        m = len(x)
        zeros = np.zeros(m, dtype=np.int64)
        full = np.full(m, n, dtype=np.int64)
        free = ~np.isfinite(hint_s)
        i = self._nearest(x, y, zeros, full) if free.all() else None
        if i is None:
            hs = self.normalise(np.where(free, S[0], hint_s))
            if not self.closed:
                hs = np.minimum(np.maximum(hs, S[0]), S[-1])
            lo = np.maximum(0, np.searchsorted(S, hs - search_radius, side="left") - 1)
            hi = np.minimum(n, np.searchsorted(S, hs + search_radius, side="right") + 1)
            i = self._nearest(x, y, lo, hi)
            if self.closed:
                low = hs - search_radius < S[0]
                if low.any():
                    a = np.searchsorted(S, hs - search_radius + self.length, side="left")
                    j = self._nearest(x, y, np.where(low, np.minimum(a, n - 1), 0), np.where(low, full, 1))
                    i = np.where(low & (self._dist2(x, y, j) < self._dist2(x, y, i)), j, i)
                high = hs + search_radius > S[-1]
                if high.any():
                    b = np.searchsorted(S, hs + search_radius - self.length, side="right")
                    j = self._nearest(x, y, zeros, np.where(high, np.maximum(b, 1), 1))
                    i = np.where(high & (self._dist2(x, y, j) < self._dist2(x, y, i)), j, i)
            if free.any():
                i = np.where(free, self._nearest(x, y, zeros, full), i)
        s = S[i]
        if self.closed:
            lo_s, hi_s = s - self._h_prev.take(i), s + self._h_next.take(i)
        else:
            lo_s, hi_s = self._lo_s.take(i), self._hi_s.take(i)
        active = np.ones(m, dtype=bool)
        for _ in range(8):
            px, py, th, c = self.evaluate(s, 4)
            ct, st = np.cos(th), np.sin(th)
            g = (x - px) * ct + (y - py) * st
            d = -(x - px) * st + (y - py) * ct
            e = 1.0 - d * c
            small = ~(np.abs(e) > 0.1)    # near the centre of curvature (or NaN): |e| pushed to 0.1
            if small.any():
                e = np.where(small, np.where(e != 0, np.copysign(0.1, e), 0.1), e)
            step = g / e
            s_new = np.minimum(np.maximum(s + step, lo_s), hi_s)
            converged = np.abs(s_new - s) < 1e-12
            s = np.where(active, s_new, s)
            active = active & ~converged
            if not active.any():
                break
        px, py, th, c, dc, ddc = self.evaluate(s)
        d = -(x - px) * np.sin(th) + (y - py) * np.cos(th)
        return self.normalise(s), d, th, c, dc, ddc


class BatchPathTracker:
    """:class:`car_control.reference.path_coordinates.PathTracker` for N runs on one SampledPath each
    (the projection hint per run; :meth:`reset` rows start with a whole-path search)."""

    def __init__(self) -> None:
        self._paths: dict[int, BatchPath] = {}
        self._key: object | None = None
        self._whole: BatchPath | None = None
        self.hint_s: np.ndarray | None = None

    def reset(self, rows: np.ndarray | None = None) -> None:
        """Forget the hint of ``rows`` (a boolean mask; None: all)."""
        if rows is None or self.hint_s is None:
            self.hint_s = None
        else:
            self.hint_s = np.where(rows, np.nan, self.hint_s)

    def evaluate(self, s: np.ndarray, parts: int = 6) -> tuple[np.ndarray, ...]:
        """:meth:`SampledPath.evaluate` of each run's path at its arc length ``s`` [N] (m): (x, y,
        theta_t, c, c', c''), or its first ``parts`` (:meth:`BatchPath.evaluate`), e.g. a pure-pursuit
        carrot ahead of the projection. Uses the paths of the last :meth:`coordinates` call."""
        if self._whole is not None:
            return self._whole.evaluate(s, parts)
        out = [np.empty(len(s)) for _ in range(parts)]
        for path, rows in self._groups:
            for o, g in zip(out, path.evaluate(s[rows], parts)):
                o[rows] = g
        return tuple(out)

    def coordinates(self, states: np.ndarray, paths) -> tuple[np.ndarray, ...]:
        """(s, d, theta_p, phi, c, dc, ddc) per run, as :func:`to_path_coordinates` with the hint."""
        if paths is not self._key:   # a new set of references: every tracker starts afresh
            self._key = paths
            self.hint_s = None
            groups: dict[int, list[int]] = {}
            for i, p in enumerate(paths):
                if not isinstance(p, SampledPath):
                    raise TypeError(f"batch path tracking needs a SampledPath, got {type(p).__name__}")
                groups.setdefault(id(p), []).append(i)
                self._paths.setdefault(id(p), BatchPath(p))
            self._groups = [(self._paths[k], np.asarray(v)) for k, v in groups.items()]
            # One path for every run (the usual sweep group): no gather / scatter of rows.
            self._whole = self._groups[0][0] if len(self._groups) == 1 else None
        m = len(states)
        if self.hint_s is None:
            self.hint_s = np.full(m, np.nan)
        if self._whole is not None:
            out = self._whole.locate(states[:, 0], states[:, 1], self.hint_s)
        else:
            out = [np.empty(m) for _ in range(6)]
            for path, rows in self._groups:
                got = path.locate(states[rows, 0], states[rows, 1], self.hint_s[rows])
                for o, g in zip(out, got):
                    o[rows] = g
        s, d, theta_t, c, dc, ddc = out
        theta = states[:, 2]
        theta_p = np.mod(theta - theta_t + math.pi, 2.0 * math.pi) - math.pi   # wrap_angle
        self.hint_s = s
        return s, d, theta_p, states[:, 3], c, dc, ddc
