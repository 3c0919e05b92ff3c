"""Reference generation from a flat output, Sect. 3.1 (pure).

- :func:`car_reference`: eqs. (21)-(24), the reference car state ``(x_d, y_d, theta_d, phi_d)`` and
  inputs ``(v_d1, v_d2)`` from a :class:`~car_control.reference.types.FlatOutputSample`, forward
  (``direction = +1``) or backward (``-1``: ``v = -sqrt(...)``).
- :func:`chained_reference`: the same in the (2,4) chained form (8): ``x_d2 = N/xd'^3``,
  ``x_d3 = yd'/xd'``, ``u_d1 = xd'``, ``u_d2 = (N' xd' - 3 N xd'')/xd'^4``.
- :func:`heading_rates`: theta_d and its first two time derivatives (the columns of a table).
- :class:`TimedCurve`: the path-parameter version, a geometric curve ``p(sigma)`` driven by a timing
  law ``sigma(t)`` (e.g. :class:`RestToRestTiming`), for motions that start or end at rest: the
  reference is computed in sigma (eq. (25) and the sigma forms of (22)-(24)) and
  ``v_di(t) = w_di(sigma(t)) sigma'(t)``, so it stays defined where ``v_d1 = 0``.
- :func:`tracking_errors`: reference minus actual car state.

The table forms of a trajectory in :mod:`car_control.reference.trajectory` (eager) and
:mod:`car_control.reference.curve_trajectory` (lazy).

Notation: ``N = yd'' xd' - xd'' yd'``, ``N' = yd''' xd' - xd''' yd'``, ``v = +-sqrt(xd'^2 + yd'^2)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, Sequence

from car_common.frames import wrap_angle_atan2
from car_control.reference.types import FlatOutputSample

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
    v2 = (wheelbase * v * (dn * v * v - 3.0 * n * (dx * ddx + dy * ddy))
          / (v3 * v3 + wheelbase * wheelbase * n * n))           # (24)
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


def tracking_errors(state: Sequence[float], ref: CarReference) -> dict[str, float]:
    """Errors reference minus actual of the car state: ex, ey (m), etheta, ephi (rad, wrapped)."""
    x, y, theta, phi = state
    return {"ex": ref.x - x, "ey": ref.y - y, "etheta": wrap_angle_atan2(ref.theta - theta), "ephi": ref.phi - phi}
