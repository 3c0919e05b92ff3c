"""Built-in flat outputs (x_d(t), y_d(t)) of the rear-axle midpoint, with analytic derivatives (pure).

Sect. 3.1: a trajectory is feasible for the car when it is three times differentiable; from the
flat output and its derivatives up to third order (21)-(24) give the reference state and inputs.
Every curve here returns those derivatives in closed form as a
:class:`~car_control.reference.types.FlatOutputSample`; ``t`` is the curve's own time (s, from its
start, any real value).

Curves (``make_curve(name, params, direction)``):

- ``line``: ``x = x0 + speed cos(heading) t``, ``y = y0 + speed sin(heading) t``.
  Params ``speed`` (> 0 m/s, 1.0), ``heading`` (rad, 0.0), ``x0``, ``y0`` (m, 0.0).
- ``circle``: ``x = x0 + R sin(w t)``, ``y = y0 + R (1 - cos(w t))`` (Sect. 3.1: starts at
  ``(x0, y0)`` heading along +x, centre ``(x0, y0 + R)``; counter-clockwise for ``w > 0``,
  clockwise for ``w < 0``). ``v_d1 = R|w|``, ``v_d2 = 0``, ``phi_d = atan(l/R)`` (sign of w).
  Params ``radius`` R (> 0 m, 1.0), ``angular_velocity`` w (nonzero rad/s, 1.0), ``x0``, ``y0``.
- ``sinusoid``: eq. (27), ``x = speed t``, ``y = A sin(w t)``; with speed 1, ``u_d1 = 1``,
  ``u_d2 = -A w^3 cos(w t)``. Params ``amplitude`` A (m, 1.0), ``angular_frequency`` w
  (> 0 rad/s, pi), ``speed`` (> 0 m/s, 1.0).
- ``eight``: the Lissajous figure eight ``x = x0 + a sin(w t)``, ``y = y0 + (a/2) sin(2 w t)``:
  starts at ``(x0, y0)`` (the crossing point) heading pi/4, one loop every ``2 pi / w`` s; its
  speed ``a w sqrt(cos^2(wt) + cos^2(2wt))`` stays in ``[(sqrt(7)/4) a w, sqrt(2) a w]`` (never zero); the
  curvature is ``-+1/a`` at the far ends ``x = x0 +- a`` and 0 at the crossing point.
  Params ``size`` a (> 0 m, 1.0), ``angular_frequency`` w (> 0 rad/s, 0.5), ``x0``, ``y0``.
- ``cusp``: a motion that drives forward, comes to rest at ``t = cusp_time`` and reverses. With
  ``tau = t - T`` (``T = cusp_time``): ``x = x0 - (speed/(2T)) tau^2``, ``y = y0 + lateral (tau/T)^5``.
  It starts (t = 0) at ``(x0 - speed T/2, y0 - lateral)`` driving at ``speed`` towards the cusp point
  ``(x0, y0)``, stops there with the heading along +x and zero curvature, and backs out along the
  other branch (mirror image in y), reaching ``(x0 - speed T/2, y0 + lateral)`` at ``t = 2T``.
  The heading and steering of the reference car are continuous through the cusp; only v_d1 changes
  sign there, so the sample's ``direction`` is the requested direction before ``T`` and its opposite
  from ``T`` on. Because v_d1 = 0 at ``T``, trajectory-tracking laws (29), (42), (51) cannot track it
  exactly through the cusp (Sect. 3.3.2); it is meant for path-following tests with direction
  changes, and for checking the zero-velocity guards. Params ``speed`` (> 0 m/s, 1.0),
  ``cusp_time`` T (> 0 s, 2.0), ``lateral`` (m, 0.2), ``x0``, ``y0`` (m, 0.0).

- ``reeds_shepp``: not a flat output but a path source (``reference.kind: path`` only): the shortest
  Reeds-Shepp path (cusps included) from ``(start_x, start_y, start_theta)`` to ``(goal_x, goal_y,
  goal_theta)`` with turning radius ``turning_radius`` (m; ``l / tan(phi_max)`` for a steering limit
  ``phi_max``), computed by OMPL and sampled every ``spacing`` m
  (:mod:`car_control.reference.reeds_shepp`). Params ``start_*``, ``goal_*`` (m, rad; 0.0 but start_y 1.0: the
  1 m sideways parking move), ``turning_radius`` (> 0 m, 1.0), ``spacing`` (m, 0.01).

Line, circle, sinusoid and eight also give exact derivatives of any order
(:meth:`Curve.derivatives_upto`, ``has_derivatives_upto = True``): the laws of a car towing N trailers
need the last axle's up to order N + 3 (:mod:`car_control.reference.derivatives`).

``direction="backward"`` drives the same flat output backwards: the derivatives are unchanged and
the samples carry ``direction = -1`` (v = -sqrt(...) in (21)), so the reference heading is turned by
pi and the reference steering angle changes sign.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Mapping

from car_control.reference.types import FlatOutputSample

Derivatives = tuple[float, float, float, float, float, float, float, float]

DIRECTIONS = {"forward": 1, "backward": -1}


def _finite(v: float) -> bool:
    return math.isfinite(v)


def _positive(v: float) -> bool:
    return math.isfinite(v) and v > 0


def _nonzero(v: float) -> bool:
    return math.isfinite(v) and v != 0


#: name -> (default, check, valid range text)
ParamSpec = Mapping[str, tuple[float, Callable[[float], bool], str]]


def _parse_params(curve: str, spec: ParamSpec, params: Mapping[str, Any] | None) -> dict[str, float]:
    """Defaults overridden by ``params``; unknown names and bad values raise ValueError."""
    params = dict(params or {})
    unknown = sorted(set(params) - set(spec))
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(f'{curve}.{u}' for u in unknown)} of curve "
                         f"{curve!r}; known: {', '.join(sorted(spec))}")
    out: dict[str, float] = {}
    for name, (default, ok, valid) in spec.items():
        value = params.get(name, default)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{curve}.{name} must be {valid}, got {value!r}") from None
        if isinstance(value, bool) or not ok(number):
            raise ValueError(f"{curve}.{name} must be {valid}, got {value!r}")
        out[name] = number
    return out


class Curve:
    """A flat output (x_d(t), y_d(t)) with analytic derivatives up to third order.

    ``sample(t)`` takes the curve's own time ``t`` (s, from its start). ``duration`` is the natural
    length of the motion (``inf`` for curves that go on for ever). Subclasses implement
    :meth:`derivatives`.
    """

    name: str = ""
    spec: ParamSpec = {}
    duration: float = math.inf

    def __init__(self, params: Mapping[str, Any] | None = None, direction: str = "forward"):
        if direction not in DIRECTIONS:
            raise ValueError(f"direction must be forward or backward, got {direction!r}")
        self.params = _parse_params(self.name, self.spec, params)
        self.direction_name = direction
        self.direction = DIRECTIONS[direction]
        self._setup(**self.params)

    def _setup(self, **params: float) -> None:
        """Precompute constants from the validated parameters."""

    def derivatives(self, t: float) -> Derivatives:
        """(x, y, dx, dy, ddx, ddy, dddx, dddy) at curve time ``t`` (SI units)."""
        raise NotImplementedError

    def direction_at(self, t: float) -> int:
        """Sign of v_d1 in (21) at ``t``: +1 forward, -1 backward."""
        return self.direction

    #: True for curves whose :meth:`derivatives_upto` gives exact derivatives of any order (the
    #: trailer laws need order N + 3).
    has_derivatives_upto: bool = False

    def derivatives_upto(self, t: float, order: int) -> tuple[list[float], list[float]]:
        """``([x, x', ..., x^(order)], [y, ..., y^(order)])`` at curve time ``t``, exact (SI units).
        Curves without them refuse (ValueError)."""
        raise ValueError(f"curve {self.name!r} gives no derivatives beyond third order "
                         f"(curves that do: {', '.join(c.name for c in CURVES.values() if c.has_derivatives_upto)})")

    def sample(self, t: float) -> FlatOutputSample:
        return FlatOutputSample(*self.derivatives(t), direction=self.direction_at(t))

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r}, {self.direction_name!r})"


class Line(Curve):
    """Straight line at constant speed."""

    name = "line"
    spec = {"speed": (1.0, _positive, "> 0 m/s"), "heading": (0.0, _finite, "finite (rad)"),
            "x0": (0.0, _finite, "finite (m)"), "y0": (0.0, _finite, "finite (m)")}

    def _setup(self, speed: float, heading: float, x0: float, y0: float) -> None:
        self._vx = speed * math.cos(heading)
        self._vy = speed * math.sin(heading)
        self._x0, self._y0 = x0, y0

    def derivatives(self, t: float) -> Derivatives:
        return (self._x0 + self._vx * t, self._y0 + self._vy * t, self._vx, self._vy, 0.0, 0.0, 0.0, 0.0)

    has_derivatives_upto = True

    def derivatives_upto(self, t: float, order: int) -> tuple[list[float], list[float]]:
        zeros = [0.0] * max(order - 1, 0)
        xs = [self._x0 + self._vx * t, self._vx, *zeros][:order + 1]
        ys = [self._y0 + self._vy * t, self._vy, *zeros][:order + 1]
        return xs, ys


class Circle(Curve):
    """Circle of Sect. 3.1: x = x0 + R sin(wt), y = y0 + R(1 - cos(wt))."""

    name = "circle"
    spec = {"radius": (1.0, _positive, "> 0 m"), "angular_velocity": (1.0, _nonzero, "finite, nonzero (rad/s)"),
            "x0": (0.0, _finite, "finite (m)"), "y0": (0.0, _finite, "finite (m)")}

    def _setup(self, radius: float, angular_velocity: float, x0: float, y0: float) -> None:
        self._r, self._w, self._x0, self._y0 = radius, angular_velocity, x0, y0

    def derivatives(self, t: float) -> Derivatives:
        r, w = self._r, self._w
        s, c = math.sin(w * t), math.cos(w * t)
        rw, rw2, rw3 = r * w, r * w * w, r * w * w * w
        return (self._x0 + r * s, self._y0 + r * (1.0 - c), rw * c, rw * s, -rw2 * s, rw2 * c, -rw3 * c, -rw3 * s)

    has_derivatives_upto = True

    def derivatives_upto(self, t: float, order: int) -> tuple[list[float], list[float]]:
        """``x^(k) = R w^k sin(w t + k pi/2)``, ``y^(k) = -R w^k cos(w t + k pi/2)`` (k >= 1)."""
        r, w = self._r, self._w
        xs = [self._x0 + r * math.sin(w * t)]
        ys = [self._y0 + r * (1.0 - math.cos(w * t))]
        for k in range(1, order + 1):
            a = w * t + 0.5 * k * math.pi
            xs.append(r * w ** k * math.sin(a))
            ys.append(-r * w ** k * math.cos(a))
        return xs, ys


class Sinusoid(Curve):
    """Eq. (27): x = speed t, y = A sin(w t)."""

    name = "sinusoid"
    spec = {"amplitude": (1.0, _finite, "finite (m)"),
            "angular_frequency": (math.pi, _positive, "> 0 rad/s"),
            "speed": (1.0, _positive, "> 0 m/s")}

    def _setup(self, amplitude: float, angular_frequency: float, speed: float) -> None:
        self._a, self._w, self._v = amplitude, angular_frequency, speed

    def derivatives(self, t: float) -> Derivatives:
        a, w = self._a, self._w
        s, c = math.sin(w * t), math.cos(w * t)
        return (self._v * t, a * s, self._v, a * w * c, 0.0, -a * w * w * s, 0.0, -a * w * w * w * c)

    has_derivatives_upto = True

    def derivatives_upto(self, t: float, order: int) -> tuple[list[float], list[float]]:
        """``x^(k) = speed`` (k = 1), 0 (k > 1); ``y^(k) = A w^k sin(w t + k pi/2)``."""
        a, w = self._a, self._w
        xs = ([self._v * t, self._v] + [0.0] * order)[:order + 1]
        ys = [a * w ** k * math.sin(w * t + 0.5 * k * math.pi) for k in range(order + 1)]
        return xs, ys


class Eight(Curve):
    """Lissajous figure eight: x = x0 + a sin(wt), y = y0 + (a/2) sin(2wt)."""

    name = "eight"
    spec = {"size": (1.0, _positive, "> 0 m"), "angular_frequency": (0.5, _positive, "> 0 rad/s"),
            "x0": (0.0, _finite, "finite (m)"), "y0": (0.0, _finite, "finite (m)")}

    def _setup(self, size: float, angular_frequency: float, x0: float, y0: float) -> None:
        self._a, self._w, self._x0, self._y0 = size, angular_frequency, x0, y0

    def derivatives(self, t: float) -> Derivatives:
        a, w = self._a, self._w
        s1, c1 = math.sin(w * t), math.cos(w * t)
        s2, c2 = math.sin(2.0 * w * t), math.cos(2.0 * w * t)
        h = 0.5 * a
        return (self._x0 + a * s1, self._y0 + h * s2,
                a * w * c1, 2.0 * h * w * c2,
                -a * w * w * s1, -4.0 * h * w * w * s2,
                -a * w * w * w * c1, -8.0 * h * w * w * w * c2)

    has_derivatives_upto = True

    def derivatives_upto(self, t: float, order: int) -> tuple[list[float], list[float]]:
        """``x^(k) = a w^k sin(w t + k pi/2)``, ``y^(k) = (a/2) (2w)^k sin(2 w t + k pi/2)``."""
        a, w = self._a, self._w
        xs = [a * w ** k * math.sin(w * t + 0.5 * k * math.pi) for k in range(order + 1)]
        ys = [0.5 * a * (2.0 * w) ** k * math.sin(2.0 * w * t + 0.5 * k * math.pi) for k in range(order + 1)]
        xs[0] += self._x0
        ys[0] += self._y0
        return xs, ys


class Cusp(Curve):
    """Forward to a cusp at t = T, then backward: x = x0 - (speed/2T) tau^2, y = y0 + lateral (tau/T)^5."""

    name = "cusp"
    spec = {"speed": (1.0, _positive, "> 0 m/s"), "cusp_time": (2.0, _positive, "> 0 s"),
            "lateral": (0.2, _finite, "finite (m)"),
            "x0": (0.0, _finite, "finite (m)"), "y0": (0.0, _finite, "finite (m)")}

    def _setup(self, speed: float, cusp_time: float, lateral: float, x0: float, y0: float) -> None:
        self._s = speed / cusp_time               # x'' = -s
        self._b = lateral / cusp_time ** 5        # y = b tau^5
        self._t_cusp, self._x0, self._y0 = cusp_time, x0, y0
        self.duration = 2.0 * cusp_time

    def derivatives(self, t: float) -> Derivatives:
        tau = t - self._t_cusp
        s, b = self._s, self._b
        t2 = tau * tau
        t3 = t2 * tau
        return (self._x0 - 0.5 * s * t2, self._y0 + b * t3 * t2,
                -s * tau, 5.0 * b * t2 * t2,
                -s, 20.0 * b * t3,
                0.0, 60.0 * b * t2)

    def direction_at(self, t: float) -> int:
        return self.direction if t < self._t_cusp else -self.direction


class ReedsShepp(Curve):
    """A path source, not a flat output: the shortest Reeds-Shepp path from the start pose to the
    goal pose with turning radius ``turning_radius`` (:mod:`car_control.reference.reeds_shepp`, OMPL).

    It only makes paths (``reference.kind: path``): :meth:`path_points` gives its samples in travel
    order, with cusps; :meth:`derivatives` refuses (its curvature jumps, so it has no third
    derivative for (21)-(24)). A scenario sets the start to its initial state and the radius to
    ``l / tan(phi_max)`` of its steering limit.
    """

    name = "reeds_shepp"
    spec = {"start_x": (0.0, _finite, "finite (m)"), "start_y": (1.0, _finite, "finite (m)"),
            "start_theta": (0.0, _finite, "finite (rad)"),
            "goal_x": (0.0, _finite, "finite (m)"), "goal_y": (0.0, _finite, "finite (m)"),
            "goal_theta": (0.0, _finite, "finite (rad)"),
            "turning_radius": (1.0, _positive, "> 0 m (l / tan(phi_max))"),
            "spacing": (0.01, lambda v: math.isfinite(v) and 1e-3 <= v <= 0.1, "in [0.001, 0.1] m")}

    def _setup(self, start_x: float, start_y: float, start_theta: float, goal_x: float, goal_y: float,
               goal_theta: float, turning_radius: float, spacing: float) -> None:
        if self.direction != 1:
            raise ValueError("reeds_shepp plans its own directions of travel: use direction forward")
        from car_control.reference.reeds_shepp import plan

        self.plan = plan((start_x, start_y, start_theta), (goal_x, goal_y, goal_theta), turning_radius, spacing)
        self.duration = self.plan.length

    def path_points(self) -> tuple[list[float], list[float]]:
        """The path's samples ``(x, y)`` (m) in travel order, cusp points included."""
        return list(self.plan.x), list(self.plan.y)

    def derivatives(self, t: float) -> Derivatives:
        raise ValueError("curve reeds_shepp is a path (reference.kind: path), not a trajectory")


CURVES: dict[str, type[Curve]] = {c.name: c for c in (Line, Circle, Sinusoid, Eight, Cusp, ReedsShepp)}


def curve_names() -> list[str]:
    """Names accepted by :func:`make_curve`, sorted."""
    return sorted(CURVES)


def make_curve(name: str, params: Mapping[str, Any] | None = None, direction: str = "forward") -> Curve:
    """The built-in curve ``name`` with ``params`` (unknown names/values raise ValueError)."""
    if name not in CURVES:
        raise ValueError(f"unknown curve {name!r}; known curves: {', '.join(curve_names())}")
    return CURVES[name](params, direction)
