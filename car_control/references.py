"""Reference generation from a flat output, Sect. 3.1 (pure).

- :func:`car_reference`: eqs. (21)-(24), the reference car state ``(x_d, y_d, theta_d, phi_d)`` and
  inputs ``(v_d1, v_d2)`` from a :class:`~car_control.reference_types.FlatOutputSample`, forward
  (``direction = +1``) or backward (``-1``: ``v = -sqrt(...)``).
- :func:`chained_reference`: the same in the (2,4) chained form (8): ``x_d2 = N/xd'^3``,
  ``x_d3 = yd'/xd'``, ``u_d1 = xd'``, ``u_d2 = (N' xd' - 3 N xd'')/xd'^4``.
- :class:`TimedCurve`: the path-parameter version, a geometric curve ``p(sigma)`` driven by a timing
  law ``sigma(t)`` (e.g. :class:`RestToRestTiming`), for motions that start or end at rest: the
  reference is computed in sigma (eq. (25) and the sigma forms of (22)-(24)) and
  ``v_di(t) = w_di(sigma(t)) sigma'(t)``, so it stays defined where ``v_d1 = 0``.
- :class:`SampledTrajectory`: the table form of a trajectory (what a trajectory message carries;
  the controller interpolates a received ``reference_trajectory`` with it).
- :class:`CurveTrajectory`: the same table of a curve, evaluated lazily in bounded chunks (O(1)
  to build, O(chunk) memory whatever the run's length); the headless runner and the ROS
  controller (from the planner's ``reference_spec``) both sample this object.

Notation: ``N = yd'' xd' - xd'' yd'``, ``N' = yd''' xd' - xd''' yd'``, ``v = +-sqrt(xd'^2 + yd'^2)``.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, Sequence

import numpy as np

from car_control.reference_types import FlatOutputSample

#: Below this reference speed (m/s) (21)-(24) are treated as undefined (v_d1 = 0).
ZERO_SPEED = 1e-9
#: Below this |xd'| (m/s) the chained reference is singular (theta_d = +-pi/2).
CHAINED_MIN_XDOT = 1e-6


@dataclass(frozen=True)
class ReferenceSample(FlatOutputSample):
    """A flat-output sample with what is known beyond the time derivatives.

    ``path``: the derivatives with respect to the path parameter sigma (x', y', x'', ...), and
    ``sigma``, ``sigma_dot``, ``sigma_ddot``, ``sigma_dddot`` the timing law, when the sample comes
    from a :class:`TimedCurve`; then :func:`car_reference` uses the sigma form, defined at rest.
    ``theta``: the reference heading (rad) when known otherwise (a sampled table), used where the
    velocity vanishes.
    """

    path: FlatOutputSample | None = None
    sigma: float = 0.0
    sigma_dot: float = 0.0
    sigma_ddot: float = 0.0
    sigma_dddot: float = 0.0
    theta: float | None = None


class CarReference(NamedTuple):
    """Reference state and inputs of the car, eqs. (21)-(24). ``guard`` is non-empty where the
    formulas are undefined (``zero_velocity``: v_d1 = 0 without a path parameterisation)."""

    x: float
    y: float
    theta: float
    phi: float
    v1: float
    v2: float
    guard: str = ""


class ChainedReference(NamedTuple):
    """Reference state and inputs of the (2,4) chained form (26). ``guard`` is
    ``chained_singularity`` where xd' = 0 (theta_d = +-pi/2); xd' is then replaced by
    ``+-CHAINED_MIN_XDOT`` so every value stays finite."""

    x1: float
    x2: float
    x3: float
    x4: float
    u1: float
    u2: float
    guard: str = ""


def _state_and_inputs(dx: float, dy: float, ddx: float, ddy: float, dddx: float, dddy: float,
                      direction: int, wheelbase: float) -> tuple[float, float, float, float] | None:
    """(theta, phi, v1, v2) from (21)-(24); None where v = 0."""
    speed = math.sqrt(dx * dx + dy * dy)
    if speed < ZERO_SPEED:
        return None
    v = speed if direction >= 0 else -speed                      # (21)
    n = ddy * dx - ddx * dy
    dn = dddy * dx - dddx * dy
    theta = math.atan2(dy / v, dx / v)                           # (22)
    v3 = v * v * v
    phi = math.atan(wheelbase * n / v3)                          # (23)
    v2 = wheelbase * v * (dn * v * v - 3.0 * n * (dx * ddx + dy * ddy)) / (v3 * v3 + wheelbase * wheelbase * n * n)  # (24)
    return theta, phi, v, v2


def _rest_heading(sample: FlatOutputSample) -> tuple[float, str]:
    """Heading where v = 0: the table's theta if known, else the direction of the acceleration
    (signed by ``direction``; exact when starting from rest or leaving a cusp)."""
    theta = getattr(sample, "theta", None)
    if theta is not None:
        return theta, "zero_velocity"
    d = 1.0 if sample.direction >= 0 else -1.0
    if math.hypot(sample.ddx, sample.ddy) > ZERO_SPEED:
        return math.atan2(d * sample.ddy, d * sample.ddx), "zero_velocity"
    return 0.0, "zero_velocity"


def car_reference(sample: FlatOutputSample, wheelbase: float) -> CarReference:
    """Eqs. (21)-(24): the reference car state (x_d, y_d, theta_d, phi_d) and inputs (v_d1, v_d2).

    A :class:`ReferenceSample` with a ``path`` uses the sigma form: the formulas applied to the
    path derivatives give (theta_d, phi_d, w_d1, w_d2), and ``v_di = w_di sigma'`` (Sect. 3.1).
    Otherwise, where v = 0 the formulas are undefined: the heading comes from :func:`_rest_heading`,
    ``phi_d = 0``, ``v_d1 = v_d2 = 0`` and ``guard = "zero_velocity"``.
    """
    path = getattr(sample, "path", None)
    if path is not None:
        res = _state_and_inputs(path.dx, path.dy, path.ddx, path.ddy, path.dddx, path.dddy,
                                path.direction, wheelbase)
        if res is not None:
            theta, phi, w1, w2 = res
            sd = sample.sigma_dot
            return CarReference(sample.x, sample.y, theta, phi, w1 * sd, w2 * sd)
    res = _state_and_inputs(sample.dx, sample.dy, sample.ddx, sample.ddy, sample.dddx, sample.dddy,
                            sample.direction, wheelbase)
    if res is None:
        theta, guard = _rest_heading(sample)
        return CarReference(sample.x, sample.y, theta, 0.0, 0.0, 0.0, guard)
    theta, phi, v1, v2 = res
    return CarReference(sample.x, sample.y, theta, phi, v1, v2)


def heading_rates(sample: FlatOutputSample) -> tuple[float, float, float]:
    """(theta_d, theta_d', theta_d'') of the reference: (22), ``theta' = N/v^2`` and
    ``theta'' = (N' v^2 - 2 N (xd' xd'' + yd' yd''))/v^4``. In the sigma form
    ``theta' = theta_sigma sigma'``, ``theta'' = theta_sigma2 sigma'^2 + theta_sigma sigma''``.
    Where v = 0 (no path parameterisation) the rates are 0."""
    path = getattr(sample, "path", None)
    if path is not None:
        r = _heading_rates(path)
        if r is not None:
            sd, sdd = sample.sigma_dot, sample.sigma_ddot
            return r[0], r[1] * sd, r[2] * sd * sd + r[1] * sdd
    r = _heading_rates(sample)
    if r is None:
        return _rest_heading(sample)[0], 0.0, 0.0
    return r


def _heading_rates(s: FlatOutputSample) -> tuple[float, float, float] | None:
    v2 = s.dx * s.dx + s.dy * s.dy
    if v2 < ZERO_SPEED * ZERO_SPEED:
        return None
    v = math.sqrt(v2) if s.direction >= 0 else -math.sqrt(v2)
    n = s.ddy * s.dx - s.ddx * s.dy
    dn = s.dddy * s.dx - s.dddx * s.dy
    theta = math.atan2(s.dy / v, s.dx / v)
    return theta, n / v2, (dn * v2 - 2.0 * n * (s.dx * s.ddx + s.dy * s.ddy)) / (v2 * v2)


def chained_reference(sample: FlatOutputSample, wheelbase: float) -> ChainedReference:
    """Sect. 3.1, chained form (26): ``x_d1 = x_d``, ``x_d2 = N/xd'^3``, ``x_d3 = yd'/xd'``,
    ``x_d4 = y_d``, ``u_d1 = xd'``, ``u_d2 = (N' xd' - 3 N xd'')/xd'^4``.

    The result does not depend on the wheelbase (tan(phi_d)/l = N/v^3 cancels it); the argument is
    kept for symmetry with :func:`car_reference`. Valid forward and backward (the chained form is
    defined modulo pi in theta). Singular at xd' = 0 (theta_d = +-pi/2): see :class:`ChainedReference`.
    """
    dx = sample.dx
    guard = ""
    if abs(dx) < CHAINED_MIN_XDOT:
        dx = math.copysign(CHAINED_MIN_XDOT, dx) if dx != 0.0 else CHAINED_MIN_XDOT
        guard = "chained_singularity"
    n = sample.ddy * dx - sample.ddx * sample.dy
    dn = sample.dddy * dx - sample.dddx * sample.dy
    dx2 = dx * dx
    return ChainedReference(sample.x, n / (dx2 * dx), sample.dy / dx, sample.y, dx,
                            (dn * dx - 3.0 * n * sample.ddx) / (dx2 * dx2), guard)


# --------------------------------------------------------------------------------------------
# Path parameter and timing law
# --------------------------------------------------------------------------------------------
class TimingLaw(Protocol):
    """sigma(t) and its derivatives; held (constant, zero rates) outside [0, duration]."""

    duration: float

    def evaluate(self, t: float) -> tuple[float, float, float, float]: ...


class RestToRestTiming:
    """Quintic rest-to-rest timing law ``sigma = L (10 s^3 - 15 s^4 + 6 s^5)``, ``s = t/T``:
    ``sigma(0) = 0``, ``sigma(T) = L``, ``sigma' = sigma'' = 0`` at both ends (Sect. 3.3.2);
    held at 0 before and at L after."""

    def __init__(self, length: float, duration: float):
        if not (math.isfinite(length) and length > 0):
            raise ValueError(f"length must be > 0 (path parameter units), got {length!r}")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be > 0 s, got {duration!r}")
        self.length = float(length)
        self.duration = float(duration)

    def evaluate(self, t: float) -> tuple[float, float, float, float]:
        T, L = self.duration, self.length
        if t <= 0.0:
            return 0.0, 0.0, 0.0, 0.0
        if t >= T:
            return L, 0.0, 0.0, 0.0
        s = t / T
        s2 = s * s
        return (L * s2 * s * (10.0 - 15.0 * s + 6.0 * s2),
                L / T * 30.0 * s2 * (1.0 - 2.0 * s + s2),
                L / (T * T) * 60.0 * s * (1.0 - 3.0 * s + 2.0 * s2),
                L / (T * T * T) * 60.0 * (1.0 - 6.0 * s + 6.0 * s2))


class TimedCurve:
    """A geometric curve ``p(sigma)`` (any object with ``sample(sigma)`` giving derivatives with
    respect to sigma) driven by a timing law: ``p(t) = p(sigma(t))``.

    Time derivatives by the chain rule: ``p' = p_s s'``, ``p'' = p_ss s'^2 + p_s s''``,
    ``p''' = p_sss s'^3 + 3 p_ss s' s'' + p_s s'''``. Samples are :class:`ReferenceSample` with the
    sigma derivatives attached, so :func:`car_reference` stays defined at rest (Sect. 3.1).
    """

    def __init__(self, curve: Any, timing_law: TimingLaw):
        self.curve = curve
        self.timing_law = timing_law
        self.name = f"{getattr(curve, 'name', 'curve')}_timed"
        self.duration = float(timing_law.duration)
        self.direction = getattr(curve, "direction", 1)

    def sample(self, t: float) -> ReferenceSample:
        sigma, sd, sdd, sddd = self.timing_law.evaluate(t)
        p = self.curve.sample(sigma)
        sd2 = sd * sd
        return ReferenceSample(
            p.x, p.y, p.dx * sd, p.dy * sd,
            p.ddx * sd2 + p.dx * sdd, p.ddy * sd2 + p.dy * sdd,
            p.dddx * sd2 * sd + 3.0 * p.ddx * sd * sdd + p.dx * sddd,
            p.dddy * sd2 * sd + 3.0 * p.ddy * sd * sdd + p.dy * sddd,
            direction=p.direction, path=p, sigma=sigma, sigma_dot=sd, sigma_ddot=sdd, sigma_dddot=sddd)


# --------------------------------------------------------------------------------------------
# The table form (what travels over ROS)
# --------------------------------------------------------------------------------------------
_COLUMNS = ("x", "y", "theta", "dx", "dy", "dtheta", "ddx", "ddy", "ddtheta")


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))



def _table_sample(vals: Sequence[float], dddx: float, dddy: float, declared_direction: int) -> ReferenceSample:
    """The sample of a table row ``vals`` (x, y, theta, dx, dy, dtheta, ddx, ddy, ddtheta) with its
    third derivatives: the direction is the sign of the velocity along the heading where the table
    moves, else the declared one."""
    x, y, theta, dx, dy, _dth, ddx, ddy, _ddth = vals
    along = dx * math.cos(theta) + dy * math.sin(theta)
    direction = declared_direction
    if abs(along) > ZERO_SPEED:
        direction = 1 if along > 0 else -1
    return ReferenceSample(x, y, dx, dy, ddx, ddy, dddx, dddy, direction=direction, theta=theta)

class SampledTrajectory:
    """A trajectory as a table of samples at times ``start_time_ns + times_ns[i]``.

    Columns (numpy float64 arrays): x, y (m), theta (rad, (22)), dx, dy (m/s), dtheta (rad/s),
    ddx, ddy (m/s^2), ddtheta (rad/s^2); ``times_ns`` int64 nanoseconds from the start (strictly
    increasing, first 0 not required); ``start_time_ns`` (int, sim time of ``times_ns == 0``),
    ``direction`` (+1/-1, the trajectory's declared direction).

    :meth:`sample` takes ABSOLUTE sim time ``t`` (s): ``k = round(t 1e9) - start_time_ns``; at a
    node it returns exactly the table values; between nodes it interpolates linearly (theta along
    the shorter arc); outside the table it holds the end samples. The third derivatives are central
    differences of (ddx, ddy) over the neighbouring nodes (one-sided at the ends), interpolated the
    same way. Where the table's speed is nonzero the sample's direction is the sign of the velocity
    along the heading, otherwise the declared ``direction``; the sample also carries ``theta``.
    """

    def __init__(self, times_ns: Any, x: Any, y: Any, theta: Any, dx: Any, dy: Any, dtheta: Any,
                 ddx: Any, ddy: Any, ddtheta: Any, start_time_ns: int = 0, direction: int = 1):
        times = np.asarray(times_ns)
        if times.ndim != 1 or times.size < 1:
            raise ValueError("times_ns must be a non-empty 1-D array of nanoseconds")
        if not np.issubdtype(times.dtype, np.integer):
            if not np.all(np.isfinite(times.astype(float))) or np.any(times != np.round(times)):
                raise ValueError("times_ns must be integers (nanoseconds)")
        self.times_ns = times.astype(np.int64)
        if self.times_ns.size > 1 and np.any(np.diff(self.times_ns) <= 0):
            raise ValueError("times_ns must be strictly increasing")
        cols = {}
        for name, value in zip(_COLUMNS, (x, y, theta, dx, dy, dtheta, ddx, ddy, ddtheta)):
            arr = np.asarray(value, dtype=np.float64)
            if arr.shape != self.times_ns.shape:
                raise ValueError(f"column {name} has {arr.size} values, times_ns has {self.times_ns.size}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"column {name} must be all finite")
            cols[name] = arr
            setattr(self, name, arr)
        if direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {direction!r}")
        self.direction = int(direction)
        self.start_time_ns = int(start_time_ns)
        self.start_time = self.start_time_ns * 1e-9
        self.duration = float(self.times_ns[-1] - self.times_ns[0]) * 1e-9 if self.times_ns.size > 1 else 0.0
        # Plain Python lists for fast scalar access in sample().
        self._t = [int(v) for v in self.times_ns]
        self._cols = [cols[name].tolist() for name in _COLUMNS]
        self._dddx = self._central_difference(cols["ddx"])
        self._dddy = self._central_difference(cols["ddy"])

    def _central_difference(self, values: np.ndarray) -> list[float]:
        n = values.size
        if n < 2:
            return [0.0] * n
        t = self.times_ns.astype(np.float64) * 1e-9
        out = np.empty(n)
        out[1:-1] = (values[2:] - values[:-2]) / (t[2:] - t[:-2])
        out[0] = (values[1] - values[0]) / (t[1] - t[0])
        out[-1] = (values[-1] - values[-2]) / (t[-1] - t[-2])
        return out.tolist()

    @classmethod
    def from_curve(cls, curve: Any, start_time: float, duration: float, sample_period: float,
                   wheelbase: float) -> "SampledTrajectory":
        """The whole table of ``curve`` (curve time 0 at sim time ``start_time``) sampled every
        ``sample_period`` s over ``[0, duration]`` (the last node exactly at ``duration``): the
        eager form of :class:`CurveTrajectory`, whose nodes it takes (same values, bit for bit)."""
        lazy = CurveTrajectory(curve, start_time, duration, sample_period, wheelbase)
        return lazy.window(0, len(lazy))

    def __len__(self) -> int:
        return len(self._t)

    @property
    def end_time_ns(self) -> int:
        """Sim time of the last node, ns."""
        return self.start_time_ns + self._t[-1]

    def sample(self, t: float) -> ReferenceSample:
        """The flat output at ABSOLUTE sim time ``t`` (s); see the class docstring."""
        k = int(round(t * 1e9)) - self.start_time_ns
        times = self._t
        c = self._cols
        i = bisect.bisect_right(times, k) - 1
        if i < 0 or i >= len(times) - 1 or k == times[i]:
            i = 0 if i < 0 else i
            vals = [col[i] for col in c]
            dddx, dddy = self._dddx[i], self._dddy[i]
        else:
            f = (k - times[i]) / (times[i + 1] - times[i])
            vals = [col[i] + f * (col[i + 1] - col[i]) for col in c]
            vals[2] = c[2][i] + f * _wrap(c[2][i + 1] - c[2][i])
            dddx = self._dddx[i] + f * (self._dddx[i + 1] - self._dddx[i])
            dddy = self._dddy[i] + f * (self._dddy[i + 1] - self._dddy[i])
        return _table_sample(vals, dddx, dddy, self.direction)

    def columns(self) -> dict[str, np.ndarray]:
        """The table: times_ns and every column, by name."""
        out = {"times_ns": self.times_ns}
        out.update({name: getattr(self, name) for name in _COLUMNS})
        return out


# --------------------------------------------------------------------------------------------
# The lazy table: the same nodes, evaluated in bounded chunks
# --------------------------------------------------------------------------------------------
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
            vals[2] = theta0 + f * _wrap(nxt[2] - theta0)
            dddx = dddx + f * (dddx1 - dddx)
            dddy = dddy + f * (dddy1 - dddy)
        return _table_sample(vals, dddx, dddy, self.direction)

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


def tracking_errors(state: Sequence[float], ref: CarReference) -> dict[str, float]:
    """Errors reference minus actual of the car state: ex, ey (m), etheta, ephi (rad, wrapped)."""
    x, y, theta, phi = state
    return {"ex": ref.x - x, "ey": ref.y - y, "etheta": _wrap(ref.theta - theta), "ephi": ref.phi - phi}
