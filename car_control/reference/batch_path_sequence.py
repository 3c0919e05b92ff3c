"""Path coordinates (14) and the path chained form (15) for N runs at once, across cusps (pure, numpy).

The elementwise twin of :class:`car_control.reference.path_coordinates.PathTracker` on a
:class:`~car_control.reference.path.SampledPath` or a :class:`~car_control.reference.path.PathSequence`
(a path with cusps, followed segment by segment), and of :func:`path_chained` /
:func:`path_chained_inputs` of Sect. 2.3, eq. (15). Per run the tracker keeps the projection hint
(the previous ``s``) and the active segment; a run switches to the next segment once its ``s``
passes the end of the current one in the travel direction (sign of u1; backwards it goes to the
previous one), exactly as :meth:`PathSequence.advance`, and is then projected on the new segment
from its start (or end, backwards). The projection on one segment is
:meth:`car_control.reference.batch_path.BatchPath.locate` (same search, same Newton iterations),
one call per distinct (reference, segment) pair in use, so a batch law built on it answers as the
scalar law does (to numpy's last-bit differences from libm, see
:data:`car_tools.batch_run.EXACT_NUMPY_ENV`).

Chained form (15) with ``e = 1 - d c`` and ``cp = cos theta_p``, both clamped away from zero to
``min_margin`` (sign kept, 0 -> +; the scalar ``_guarded``)::

    x2 = -c' d tan(theta_p) - c e (1 + sin^2 theta_p)/cos^2 theta_p + e^2 tan(phi)/(l cos^3 theta_p)
    x3 = e tan(theta_p),  x4 = d
    v1 = e / cos(theta_p) u1,  v2 = alpha2 (u2 - alpha1 u1)

with alpha1, alpha2 from the analytic partials of x2 (:func:`x2_partials`, :func:`path_alphas`),
written in the same operation order as the scalar functions.
"""
from __future__ import annotations

import math
from typing import Any, NamedTuple, Sequence

import numpy as np

from car_control.reference.batch_path import BatchPath
from car_control.reference.path import PathSequence, SampledPath


# --------------------------------------------------------------------------- chained form (15)
def batch_margins(d: np.ndarray, theta_p: np.ndarray, c: np.ndarray, min_margin: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(e, cos theta_p, e clamped, cos clamped): ``_margins`` of (15) elementwise."""
    e = 1.0 - d * c
    bad_e = ~(np.abs(e) >= min_margin)
    e = np.where(bad_e, np.where(e >= 0.0, min_margin, -min_margin), e)
    cp = np.cos(theta_p)
    bad_c = ~(np.abs(cp) >= min_margin)
    cp = np.where(bad_c, np.where(cp >= 0.0, min_margin, -min_margin), cp)
    return e, cp, bad_e, bad_c


class BatchChained(NamedTuple):
    """Chained coordinates (15) of N path configurations and the pieces the inputs reuse."""

    x2: np.ndarray
    x3: np.ndarray
    x4: np.ndarray
    curvature_centre: np.ndarray   # rows where 1 - d c was clamped
    perpendicular: np.ndarray      # rows where cos(theta_p) was clamped
    e: np.ndarray
    cp: np.ndarray
    sp: np.ndarray
    tp: np.ndarray
    tphi: np.ndarray


def batch_path_chained(d: np.ndarray, theta_p: np.ndarray, phi: np.ndarray, c: np.ndarray, dc: np.ndarray,
                       wheelbase: float, min_margin: float) -> BatchChained:
    """Eq. (15) elementwise, as :func:`path_chained` (x1 = s is not needed) with its guards."""
    e, cp, bad_e, bad_c = batch_margins(d, theta_p, c, min_margin)
    sp = np.sin(theta_p)
    tp = sp / cp
    tphi = np.tan(phi)
    x2 = -dc * d * tp - c * e * (1.0 + sp * sp) / (cp * cp) + e * e * tphi / (wheelbase * cp * cp * cp)
    return BatchChained(x2, e * tp, d, bad_e, bad_c, e, cp, sp, tp, tphi)


def batch_path_chained_inputs(ch: BatchChained, u1: Any, u2: np.ndarray, d: np.ndarray, phi: np.ndarray,
                              c: np.ndarray, dc: np.ndarray, ddc: np.ndarray, wheelbase: float
                              ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`path_chained_inputs` elementwise: (v1, v2) = (e/cos(theta_p) u1, alpha2 (u2 - alpha1 u1)) (15),
    with the clamped e, cos(theta_p) and the sines, tangents of ``ch`` (the same numbers the scalar
    functions recompute)."""
    e, cp, sp, tp, tphi = ch.e, ch.cp, ch.sp, ch.tp, ch.tphi
    # x2_partials
    q = (1.0 + sp * sp) / (cp * cp)
    p = tphi / (wheelbase * cp * cp * cp)
    d_s = -ddc * d * tp - dc * e * q + c * dc * d * q - 2.0 * e * d * dc * p
    d_d = -dc * tp + c * c * q - 2.0 * c * e * p
    d_th = (-dc * d / (cp * cp) - 4.0 * c * e * sp / (cp * cp * cp)
            + 3.0 * e * e * tphi * sp / (wheelbase * cp * cp * cp * cp))
    # path_alphas
    alpha1 = d_s + d_d * e * tp + d_th * (tphi * e / (wheelbase * cp) - c)
    cphi = np.cos(phi)
    alpha2 = wheelbase * cp * cp * cp * cphi * cphi / (e * e)
    return e / cp * u1, alpha2 * (u2 - alpha1 * u1)


# --------------------------------------------------------------------------- tracker
class BatchPathSequenceTracker:
    """:class:`PathTracker` for N runs, each on a SampledPath or a PathSequence (its own hint and segment).

    ``hint_s`` (NaN: no hint, the next projection searches the whole segment) and ``segment`` are
    arrays [N]; :meth:`reset` rows start afresh (segment 0, no hint) as ``PathTracker.reset`` does.
    """

    def __init__(self) -> None:
        self._key: object | None = None
        self._paths: dict[int, BatchPath] = {}
        self.hint_s: np.ndarray | None = None
        self.segment: np.ndarray | None = None

    def reset(self, rows: np.ndarray | None = None) -> None:
        """Forget hint and segment of ``rows`` (a boolean mask; None: all)."""
        if rows is None or self.hint_s is None or self.segment is None:
            self.hint_s = self.segment = None
        else:
            self.hint_s = np.where(rows, np.nan, self.hint_s)
            self.segment = np.where(rows, 0, self.segment)

    def bind(self, paths: Sequence[Any]) -> None:
        """Take the per-run references ``paths`` (a new sequence object: every run starts afresh)."""
        if paths is self._key and self.hint_s is not None:
            return
        if paths is not self._key:
            refs: dict[int, int] = {}
            segments: list[BatchPath] = []
            offsets: list[int] = []
            counts: list[int] = []
            ref_index = np.empty(len(paths), dtype=np.int64)
            for i, p in enumerate(paths):
                j = refs.get(id(p))
                if j is None:
                    if isinstance(p, PathSequence):
                        segs = list(p.segments)
                    elif isinstance(p, SampledPath):
                        segs = [p]
                    else:
                        raise TypeError(f"path reference must be a SampledPath or PathSequence, got {type(p).__name__}")
                    j = refs[id(p)] = len(offsets)
                    offsets.append(len(segments))
                    counts.append(len(segs))
                    for sg in segs:
                        bp = self._paths.get(id(sg))
                        if bp is None or bp.path is not sg:   # not a recycled id
                            bp = self._paths[id(sg)] = BatchPath(sg)
                        segments.append(bp)
                ref_index[i] = j
            self._key = paths
            self._segments = segments
            self._offset = np.asarray(offsets, dtype=np.int64)[ref_index]
            self._count = np.asarray(counts, dtype=np.int64)[ref_index]
            self._start = np.array([sg.s[0] for sg in segments])
            self._end = np.array([sg.s[-1] for sg in segments])
            self._closed = np.array([sg.closed for sg in segments], dtype=bool)
        m = len(paths)
        self.hint_s = np.full(m, np.nan)
        self.segment = np.zeros(m, dtype=np.int64)

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per run (after :meth:`bind`): start and end arc length of its active segment, the segment's
        index and the number of segments of its reference."""
        assert self.segment is not None
        g = self._offset + self.segment
        return self._start[g], self._end[g], self.segment, self._count

    def _locate(self, states: np.ndarray, rows: np.ndarray | None, g: np.ndarray, hint: np.ndarray,
                out: list[np.ndarray]) -> None:
        """Project the runs ``rows`` (indices; None: all) onto their global segments ``g`` with hints
        ``hint``, writing (s, d, theta_t, c, dc, ddc) into ``out``."""
        first = g[0]
        if (g == first).all():   # the common case: every run on the same segment of the same path
            x = states[:, 0] if rows is None else states[rows, 0]
            y = states[:, 1] if rows is None else states[rows, 1]
            got = self._segments[first].locate(x, y, hint)
            for o, v in zip(out, got):
                if rows is None:
                    o[:] = v
                else:
                    o[rows] = v
            return
        rows = np.arange(len(states)) if rows is None else rows
        for gid in np.unique(g):   # one call per distinct (reference, segment) in use
            here = g == gid
            sel = rows[here]
            got = self._segments[gid].locate(states[sel, 0], states[sel, 1], hint[here])
            for o, v in zip(out, got):
                o[sel] = v

    def coordinates(self, states: np.ndarray, paths: Sequence[Any], direction: Any
                    ) -> tuple[np.ndarray, ...]:
        """(s, d, theta_p, phi, c, dc, ddc) per run; ``direction`` (scalar or [N]) the sign of u1."""
        self.bind(paths)
        assert self.hint_s is not None and self.segment is not None
        m = len(states)
        out = [np.empty(m) for _ in range(6)]
        seg = self.segment
        g = self._offset + seg
        self._locate(states, None, g, self.hint_s, out)
        s = out[0]
        # PathSequence.advance
        forward = np.asarray(direction) >= 0
        if forward.ndim == 0:
            forward = np.full(m, bool(forward))
        open_ = ~self._closed[g]
        ahead = forward & open_ & (s >= self._end[g]) & (seg + 1 < self._count)
        back = ~forward & open_ & (s <= self._start[g]) & (seg > 0)
        if ahead.any() or back.any():
            seg = seg + ahead - back
            g = self._offset + seg
            moved = np.flatnonzero(ahead | back)
            hint = np.where(forward, self._start[g], self._end[g])[moved]
            self._locate(states, moved, g[moved], hint, out)
            self.segment = seg
        s, d, theta_t, c, dc, ddc = out
        theta_p = np.mod(states[:, 2] - theta_t + math.pi, 2.0 * math.pi) - math.pi   # wrap_angle
        self.hint_s = s
        return s, d, theta_p, states[:, 3], c, dc, ddc
