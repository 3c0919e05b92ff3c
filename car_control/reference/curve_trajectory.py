"""The lazy table of a curve (pure): a trajectory evaluated in bounded chunks.

:class:`CurveTrajectory` has the nodes of
:meth:`car_control.reference.trajectory.SampledTrajectory.from_curve` and samples them operation for
operation as :class:`~car_control.reference.trajectory.SampledTrajectory` does, at O(1)
construction and O(chunk) memory whatever the run's length; the headless runner and the ROS
controller (from the planner's ``reference_spec``) both sample this object.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from car_common.frames import wrap_angle_atan2
from car_control.reference.flat_output import ReferenceSample, heading_rates
from car_control.reference.trajectory import SampledTrajectory, table_sample

#: Nodes per chunk of a :class:`CurveTrajectory` (each chunk ~ 11 columns x 2048 floats, ~200 kB).
CHUNK_NODES = 2048
#: Chunks a :class:`CurveTrajectory` keeps (the oldest computed is dropped first).
CACHED_CHUNKS = 4
#: Nodes of the next chunk a :class:`CurveTrajectory` evaluates ahead per ``sample`` call, so that
#: a loop sampling it in time order pays a few microseconds per step instead of a whole chunk
#: (~10 ms) every ``CHUNK_NODES`` steps (a missed period at 1 kHz in realtime).
PREFETCH_PER_SAMPLE = 2


def _check_curve_table(start_time: float, duration: float, sample_period: float, wheelbase: float) -> None:
    for name, value, ok in (("start_time", start_time, math.isfinite(start_time)),
                            ("duration", duration, math.isfinite(duration) and duration > 0),
                            ("sample_period", sample_period, math.isfinite(sample_period) and sample_period > 0),
                            ("wheelbase", wheelbase, math.isfinite(wheelbase) and wheelbase > 0)):
        if not ok:
            raise ValueError(f"{name} must be {'finite' if name == 'start_time' else '> 0'}, got {value!r}")


class CurveTrajectory:
    """The table of a curve sampled every ``sample_period`` over ``[0, duration]``, evaluated lazily.

    The nodes are those of :meth:`SampledTrajectory.from_curve`: node ``i`` at
    ``times_ns[i] = min(i period_ns, duration_ns)`` (the last node exactly at ``duration``) holds
    ``(x, y, theta, dx, dy, dtheta, ddx, ddy, ddtheta)`` of ``curve.sample(times_ns[i] 1e-9)`` and
    :func:`heading_rates`. :meth:`sample` follows :meth:`SampledTrajectory.sample` operation for
    operation (same interpolation, same central differences of (ddx, ddy) for the third
    derivatives, one-sided at the two ends, same holds outside the table), so a lazy trajectory and
    the eager table of the same curve give identical samples, bit for bit.

    Nodes are computed in chunks of ``chunk_nodes`` (plus the two neighbours the central
    differences need) when first sampled; at most ``cached_chunks`` chunks are kept. While a
    chunk is being sampled, each call also evaluates ``prefetch`` nodes of the next one, so time-
    ordered sampling never waits for a whole chunk (same values: the same node function). Memory is
    O(chunk) and construction O(1), whatever the duration: the headless runner, the metrics and the
    ROS controller (rebuilding it from the planner's ``reference_spec``) all hold this object.
    """

    def __init__(self, curve: Any, start_time: float, duration: float, sample_period: float,
                 wheelbase: float, chunk_nodes: int = CHUNK_NODES, cached_chunks: int = CACHED_CHUNKS,
                 prefetch: int = PREFETCH_PER_SAMPLE):
        _check_curve_table(start_time, duration, sample_period, wheelbase)
        period_ns = int(round(sample_period * 1e9))
        duration_ns = int(round(duration * 1e9))
        if period_ns <= 0:
            raise ValueError(f"sample_period must be >= 1 ns, got {sample_period!r}")
        if chunk_nodes < 2 or cached_chunks < 2:
            raise ValueError("chunk_nodes and cached_chunks must be >= 2")
        self.curve = curve
        self.period_ns = period_ns
        self.duration_ns = duration_ns
        # range(0, duration_ns, period_ns) plus the last node at duration_ns (from_curve's nodes).
        regular = -(-duration_ns // period_ns) if duration_ns > 0 else 0
        self._n = regular + 1 if regular else 1
        self.start_time_ns = int(round(start_time * 1e9))
        self.start_time = self.start_time_ns * 1e-9
        self.direction = 1 if int(getattr(curve, "direction", 1)) >= 0 else -1
        last = self.node_time_ns(self._n - 1)
        self.duration = float(last) * 1e-9 if self._n > 1 else 0.0
        self.end_time_ns = self.start_time_ns + last
        self.chunk_nodes = int(chunk_nodes)
        self.cached_chunks = int(cached_chunks)
        self._chunks: dict[int, tuple[list[int], list[list[float]], list[float], list[float]]] = {}
        self.chunks_computed = 0
        self.prefetch = max(0, int(prefetch))
        self._ahead: tuple[int, list[int], list[tuple]] | None = None   # (chunk, node times, rows so far)
        self.spec: dict[str, Any] | None = None   # the reference_spec it was built from, if any

    def __len__(self) -> int:
        return self._n

    def node_time_ns(self, i: int) -> int:
        """``times_ns[i]``: ns from the start of node ``i``."""
        if self._n == 1:
            return 0 if self.duration_ns <= 0 else self.duration_ns
        return min(i * self.period_ns, self.duration_ns) if i < self._n - 1 else self.duration_ns

    @property
    def nodes_held(self) -> int:
        """Nodes currently in memory (bounded by ``cached_chunks * (chunk_nodes + 2)``)."""
        return sum(len(c[0]) for c in self._chunks.values())

    # -- node evaluation ------------------------------------------------------------------------
    def _row(self, k: int) -> tuple[float, ...]:
        """The 9 column values of the node at ``k`` ns from the start, as from_curve computes them."""
        s = self.curve.sample(k * 1e-9)
        theta, dtheta, ddtheta = heading_rates(s)
        return (s.x, s.y, theta, s.dx, s.dy, dtheta, s.ddx, s.ddy, ddtheta)

    def extent_problem(self, workspace: float, probes: int = 1000) -> str:
        """'' when the table's nodes, probed at ``probes`` evenly spaced nodes (and the last), are
        finite and within ``|x|, |y| <= workspace`` (m); else why not. About 10 ms: the check a
        receiver makes without evaluating the whole table."""
        step = max(1, (self._n - 1) // max(1, probes))
        for i in [*range(0, self._n, step), self._n - 1]:
            try:
                row = self._row(self.node_time_ns(i))
            except (ValueError, OverflowError, ZeroDivisionError) as exc:
                return f"the curve cannot be evaluated at node {i}: {exc}"
            if not all(math.isfinite(v) for v in row):
                return f"a non-finite value at node {i}"
            if abs(row[0]) > workspace or abs(row[1]) > workspace:
                return (f"a point at |x| or |y| = {max(abs(row[0]), abs(row[1])):g} m is outside the workspace "
                        f"(<= {workspace:g} m)")
        return ""

    def _rows(self, first: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """(times_ns, 9 x m columns) of nodes ``first .. stop-1``."""
        times = [self.node_time_ns(i) for i in range(first, stop)]
        return np.array(times, dtype=np.int64), np.array([self._row(k) for k in times], dtype=np.float64).T

    def _chunk_span(self, c: int) -> tuple[int, int, int, int]:
        """(first, stop, lo, hi): chunk ``c`` holds nodes first .. stop-1; lo/hi = 1 when it needs
        the neighbour before/after for the central differences."""
        first = c * self.chunk_nodes
        stop = min(first + self.chunk_nodes, self._n)
        return first, stop, (1 if first > 0 else 0), (1 if stop < self._n else 0)

    def _prefetch(self, c: int) -> None:
        """Evaluate ``prefetch`` nodes of chunk ``c`` (the one after the chunk being sampled)."""
        if c * self.chunk_nodes >= self._n or c in self._chunks:
            return
        ahead = self._ahead
        if ahead is None or ahead[0] != c:
            first, stop, lo, hi = self._chunk_span(c)
            ahead = self._ahead = (c, [self.node_time_ns(i) for i in range(first - lo, stop + hi)], [])
        _, times, rows = ahead
        for k in times[len(rows):len(rows) + self.prefetch]:
            rows.append(self._row(k))
        if len(rows) == len(times):
            self._ahead = None
            self._store(c, np.array(times, dtype=np.int64), np.array(rows, dtype=np.float64).T)

    def _jerk(self, times: np.ndarray, values: np.ndarray, lo: int, hi: int) -> np.ndarray:
        """Central differences of ``values`` (a chunk with ``lo``/``hi`` neighbours) exactly as
        :meth:`SampledTrajectory._central_difference` over the whole table; ``lo``/``hi`` are 1 when
        the chunk has its neighbour before/after, 0 at the table's ends."""
        n = self._n
        m = values.size - lo - hi
        if n < 2:
            return np.zeros(m)
        t = times.astype(np.float64) * 1e-9
        out = np.empty(values.size)
        out[1:-1] = (values[2:] - values[:-2]) / (t[2:] - t[:-2])
        if lo == 0:
            out[0] = (values[1] - values[0]) / (t[1] - t[0])
        if hi == 0:
            out[-1] = (values[-1] - values[-2]) / (t[-1] - t[-2])
        return out[lo:lo + m]

    def _chunk(self, c: int) -> tuple[list[int], list[list[float]], list[float], list[float]]:
        got = self._chunks.get(c)
        if got is not None:
            return got
        first, stop, lo, hi = self._chunk_span(c)
        ahead = self._ahead
        if ahead is not None and ahead[0] == c:      # finish what the prefetch began
            self._ahead = None
            times_list, rows = ahead[1], ahead[2]
            rows += [self._row(k) for k in times_list[len(rows):]]
            return self._store(c, np.array(times_list, dtype=np.int64), np.array(rows, dtype=np.float64).T)
        times, data = self._rows(first - lo, stop + hi)
        return self._store(c, times, data)

    def _store(self, c: int, times: np.ndarray, data: np.ndarray
               ) -> tuple[list[int], list[list[float]], list[float], list[float]]:
        """Finish chunk ``c`` from the rows of its nodes and neighbours, and cache it."""
        first, stop, lo, hi = self._chunk_span(c)
        dddx = self._jerk(times, data[6], lo, hi)
        dddy = self._jerk(times, data[7], lo, hi)
        inner = slice(lo, lo + stop - first)
        got = ([int(v) for v in times[inner]], [col[inner].tolist() for col in data],
               dddx.tolist(), dddy.tolist())
        if len(self._chunks) >= self.cached_chunks:
            del self._chunks[next(iter(self._chunks))]
        self._chunks[c] = got
        self.chunks_computed += 1
        return got

    def _node(self, i: int) -> tuple[int, list[float], float, float]:
        """(times_ns[i], its 9 column values, dddx[i], dddy[i])."""
        c, j = divmod(i, self.chunk_nodes)
        t, cols, dddx, dddy = self._chunk(c)
        return t[j], [col[j] for col in cols], dddx[j], dddy[j]

    def _index(self, k: int) -> int:
        """bisect_right(times_ns, k) - 1, for the table's regular node times."""
        if k < 0:
            return -1
        if k >= self.duration_ns:
            return self._n - 1
        return min(k // self.period_ns, self._n - 2)

    # -- the SampledTrajectory interface --------------------------------------------------------
    def sample(self, t: float) -> ReferenceSample:
        """The flat output at ABSOLUTE sim time ``t`` (s); as :meth:`SampledTrajectory.sample`."""
        k = int(round(t * 1e9)) - self.start_time_ns
        i = self._index(k)
        if i < 0:
            i = 0
        ti, vals, dddx, dddy = self._node(i)
        if self.prefetch:
            self._prefetch(i // self.chunk_nodes + 1)
        if not (i >= self._n - 1 or k == ti or k < ti):
            t1, nxt, dddx1, dddy1 = self._node(i + 1)
            f = (k - ti) / (t1 - ti)
            theta0 = vals[2]
            vals = [a + f * (b - a) for a, b in zip(vals, nxt)]
            vals[2] = theta0 + f * wrap_angle_atan2(nxt[2] - theta0)
            dddx = dddx + f * (dddx1 - dddx)
            dddy = dddy + f * (dddy1 - dddy)
        return table_sample(vals, dddx, dddy, self.direction)

    def window(self, first: int, stop: int) -> SampledTrajectory:
        """Nodes ``first .. stop-1`` as an eager :class:`SampledTrajectory` (same start time and
        direction; exact node values; its own end nodes use one-sided differences)."""
        first = max(0, int(first))
        stop = min(self._n, int(stop))
        if stop <= first:
            raise ValueError(f"empty window [{first}, {stop}) of a {self._n}-node trajectory")
        times, data = self._rows(first, stop)
        return SampledTrajectory(times, *data, start_time_ns=self.start_time_ns, direction=self.direction)

    def columns(self) -> dict[str, np.ndarray]:
        """The whole table (materialised: O(duration); for tests and small references)."""
        return self.window(0, self._n).columns()

