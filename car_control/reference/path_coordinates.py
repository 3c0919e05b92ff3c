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

The sampled paths these coordinates are taken on (geometry, projection, cusps) are in
:mod:`car_control.reference.path`. :func:`to_path_coordinates` projects a car state on one
(``theta_p = theta - theta_t``); :class:`PathTracker` follows a path step by step for a strategy
(projection hint, active segment of a :class:`~car_control.reference.path.PathSequence`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from car_common.frames import wrap_angle
from car_control.reference.path import PathSequence, SampledPath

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


def to_path_coordinates(state: Sequence[float], path: SampledPath, hint_s: float | None = None
                        ) -> PathCoordinates:
    """Path coordinates (s, d, theta_p, phi) of a car state (x, y, theta, phi) plus c, c', c''."""
    x, y, theta, phi = state
    s, d, theta_t, c, dc, ddc = path.locate(x, y, hint_s)
    return PathCoordinates(s, d, wrap_angle(theta - theta_t), phi, c, dc, ddc)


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
