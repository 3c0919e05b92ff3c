"""Parking the last trailer: the nonsmooth time-varying law of Sect. 4.2 on the (2, n) chained form.

A car towing N on-axle trailers is put in Sørdalen's (2, n) chained form, n = N + 4, in the goal's
frame (:class:`car_control.trailer_chained.GoalFrame`): ``x1`` is the last axle's coordinate along
the goal heading, ``xn`` its offset to the left (m), ``x_{k-1} = L_g1 x_k / L_g1 x1``
(:func:`car_control.trailer_chained.chained_point`; N = 0 would give the chapter's (8)). The goal is
the origin of that chained state: last axle at the goal position with the goal heading, every hitch
angle and the steering angle zero. On it runs the backstepping stabiliser (85)-(88):

- (85) ``u1 = k(X(t_h)) f(t)`` on ``[t_h, t_h + T)``, ``t_h = h T``, ``f = (1 - cos w t)/2`` (78), ``T = 2 pi/w``;
- (88) ``k(X) = sat(-beta [x1 + sgn(x1) kappa |X2|^(1/(2(n-2)))], K)``, ``beta = w/pi``;
- (86) ``u2 = Gamma(k, t)^T X2`` with the ``g_ij`` of (84) built for this n
  (:class:`car_control.strategies.nonsmooth_time_varying.BacksteppingLaw`, any n >= 3);
- the vehicle inputs from ``u1 = L_g1 x1 v1``, ``u2 = L_g1 x2 v1 + L_g2 x2 v2``
  (:func:`car_control.trailer_chained.vehicle_inputs`).

Which time-varying stabiliser, and why this one. The chapter gives two, both "globally defined on
chained-form representations" of any dimension: Samson's smooth law (Sect. 4.1, Proposition 3,
(60)-(67)) and this nonsmooth one (Sect. 4.2, Propositions 4-5, stated for the general (76)). Both
generalise: the smooth one through the skew-symmetric coordinates (60)-(62) and V of (64) written
for any n, this one through the recursion (84) and the gain (88). This one is chosen because
(i) its convergence is K-exponential for any n (Proposition 5), where the smooth law's cannot be
exponential (Sect. 4.3, (91): the chapter's own car runs end 0.24 m off after 60 s, README), and a
(2, 5) chain whose x2 carries 1/(l d cos^3 beta cos^4 theta_1) only makes that tail longer; its
tuning is K, w, kappa and the n - 1 lambdas (all equal here), where the smooth law's heat function
(71) needs n - 1 amplitudes and distinct frequencies on top of its own gains; and the n-generic
construction already exists (:class:`~car_control.strategies.nonsmooth_time_varying.BacksteppingLaw`,
tested against the chapter's n = 4 formulas), so nothing new is derived here;
(ii) ``f(t_h) = 0`` with every ``x_i^d`` a multiple of ``f^2`` (83): u1, hence the last axle's speed,
can change sign only when f = 0, where the references ask x2 = .. = x_{n-1} = 0, i.e. the manoeuvre
reverses with the trailers straight in line (small hitch angles) -- the configuration from which a
reversal is least prone to jackknife (measured in ``trailer1_park``: |beta| <= 9.3e-5 rad at its nine
reversals); (iii) between samples u1 is open loop and bounded by K, so
the drive speed is bounded by ``K / (cos theta_N prod cos beta_i)``.

Guards (reported as the car's laws report them, in ``guard``):

- ``chained_domain``: the state is outside the chained form's domain
  (:func:`car_control.trailer_chained.chained_problem` with margin ``chained_margin``: ``last_heading``
  |theta_N - goal heading| >= pi/2 - margin, ``hitch_<i>``, ``steering``; the diagnostic
  ``chained_problem`` names it), or the form is not finite there; the command is a stop
  (v1 = v2 = 0): there is no chained state to feed back, and the law does not invent one. The stop is
  final unless something else moves the vehicle (the state does not change under a stop);
- ``hitch_limit``: some |beta_i| >= ``hitch_limit`` and the command would make it grow
  (:class:`car_control.strategies._hitch.HitchGuard`): forward, steering straightened, until the
  hitches are back below the limit;
- ``k_zero``: k = 0 (only at X(t_h) = 0): u1 = 0, u2 = -lambda_2 x2, as the car's law.

Gains, retuned for one trailer (n = 5; wheelbase 1 m, trailer 1 m, scenario ``trailer1_park``):
K = 3 m/s, w = pi/3 rad/s (T = 6 s, ten periods in 60 s), kappa = 8, lambda_2..5 = 6. Why: each
period moves x1 by k/beta, to -sgn(x1) G(X2) when k is not saturated, so the position error after a
sample is about kappa |X2|^(1/6) (exponent 1/(2(n-2)), 1/4 for the car): for x1 within 5 cm (1 cm)
|X2| must fall to (0.05/8)^6 = 6e-14 ((0.01/8)^6 = 4e-18), some 10^13-10^17-fold from |X2| ~ 1,
which asks for larger lambdas. The references x_i^d (83) are
divided by powers of k, so a small k (small kappa or K) asks for large hitch and steering angles.
Measured from the scenario's start (60 s, control period 0.01 s; last-axle error at the end, time
after which it stays within 5 cm and 0.05 rad, peak |beta|):

- the car's gains (K = 2, w = 1, kappa = 3, lambda = 1): 3.9 cm, 59.7 s, 0.72 rad (barely in time);
- these with lambda = 3: 5.1 cm, never; lambda = 4: 1.2 cm, 43.8 s; lambda = 6: 1 mm, 32.1 s, 0.41 rad;
- these with K = 1: 1 mm but peak 1.15 rad; K = 2: 0.63 rad; kappa = 3: 1.15 rad; and from the
  chapter's start (I) for the last axle, (-1, -1, -pi/4), K = 1, kappa = 3 end at the jackknife stop
  (hitch_limit) while the defaults reach 1 mm with a peak of 1.04 rad.

The cost of the defaults: the first period swings the last axle up to K pi/w = 9 m along the goal
axis (8 m back from the scenario's start), at up to 3 m/s. Validation: as the car's law, plus
``lambdas`` must have n - 1 entries; ``hitch_limit`` in (0, pi/2), ``chained_margin`` in (0, 0.5].
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

from car_control.reference.kinds import ReferenceKind
from car_control.reference.types import Goal
from car_control.strategies._hitch import HitchGuard, chained_or_stop, hitch_limit_gain
from car_control.strategies.base import Strategy, StrategyOutput, TrailerState, gain
from car_control.strategies.nonsmooth_time_varying import BacksteppingLaw, sampled_gain
from car_control.trailer_chained import GoalFrame, vehicle_inputs


@dataclass(frozen=True)
class TrailerParkingGains:
    K: float = gain(3.0, "saturation K of k(X) (88): the largest |u1|, the last axle's speed along the goal "
                    "heading, m/s", minimum=0.0, exclusive_minimum=True, unit="m/s")
    omega: float = gain(math.pi / 3.0, "angular frequency w of f = (1 - cos w t)/2 (78), rad/s; T = 2 pi/w "
                        "(pi/3: T = 6 s, ten periods in 60 s)", minimum=0.0, exclusive_minimum=True, unit="rad/s")
    kappa: float = gain(8.0, "kappa of G(X2) = kappa |X2|^(1/(2(n-2))) (88)", minimum=0.0, exclusive_minimum=True)
    lambdas: tuple = gain((6.0, 6.0, 6.0, 6.0), "lambda_2..lambda_n of (82)/(84): n - 1 = N + 3 numbers "
                          "(4 for one trailer)", minimum=0.0, exclusive_minimum=True)
    hitch_limit: float = hitch_limit_gain()
    chained_margin: float = gain(0.05, "margin of the chained form's domain: a stop (guard chained_domain) when "
                                 "|theta_N - goal heading|, some |beta_i| or |phi| >= pi/2 - margin, rad",
                                 minimum=0.0, maximum=0.5, exclusive_minimum=True, unit="rad")


class TrailerTimeVaryingParking(Strategy):
    """(85)-(88) on the (2, N + 4) chained form of the car with N trailers, in the goal's frame."""

    name = "trailer_time_varying_parking"
    Gains = TrailerParkingGains
    _reference_kind = ReferenceKind.GOAL
    steered_point = "last_trailer_axle"
    uses_trailers = True
    SAMPLE_TOLERANCE = 1e-9  # periods, as in nonsmooth_time_varying

    def __init__(self, wheelbase: float, gains: Any = None, trailers: Sequence[float] = ()):
        super().__init__(wheelbase, gains, trailers)
        g = self.gains
        self.n = len(self.trailer_lengths) + 4
        if len(g.lambdas) != self.n - 1:
            raise ValueError(f"{self.name}.lambdas must be {self.n - 1} numbers (lambda_2..lambda_{self.n}) for "
                             f"{len(self.trailer_lengths)} trailer(s), got {len(g.lambdas)}")
        self.law = BacksteppingLaw(self.n, g.lambdas, g.omega)
        self.period = 2.0 * math.pi / g.omega
        self.beta = g.omega / math.pi

    def reset(self) -> None:
        self._hitch = HitchGuard(self.gains.hitch_limit)
        self._k: float | None = None
        self._interval: int | None = None
        self.sample_times: list[float] = []

    def command(self, t: float, state: TrailerState, reference: Any) -> StrategyOutput:
        g = self.gains
        if not isinstance(reference, Goal):
            raise TypeError(f"{self.name} needs a Goal reference, got {type(reference).__name__}")
        frame = GoalFrame(reference.x, reference.y, reference.theta)
        point, stop = chained_or_stop(state, self.wheelbase, self.trailer_lengths, frame, g.chained_margin, self._hitch)
        if stop is not None:
            return stop
        x = point.z
        interval = math.floor(t / self.period + self.SAMPLE_TOLERANCE)
        if self._k is None or interval != self._interval:
            self._k = sampled_gain(x, self.beta, g.kappa, g.K)                       # (88)
            self._interval = interval
            self.sample_times.append(t)
        k = self._k
        fvals = self.law.f_derivatives(t)
        guard = ""
        if abs(k) < 1e-12:
            u1, u2 = 0.0, -self.law.lam[2] * x[1]
            guard = "k_zero"
        else:
            u1 = k * fvals[0]                                                            # (85)
            u2 = sum(gam * xj for gam, xj in zip(self.law.gammas(k, t, fvals), x[1:]))  # (86)
        v1, v2 = vehicle_inputs(point, u1, u2)
        v1, v2, hitch = self._hitch.apply(state, self.wheelbase, self.trailer_lengths, v1, v2)
        guard = " ".join(w for w in (guard, hitch) if w)
        diagnostics: dict[str, float | str] = {f"x{i + 1}": v for i, v in enumerate(x)}
        diagnostics.update({"k": k, "f": fvals[0], "u1": u1, "u2": u2, "sample_time": self.sample_times[-1],
                            "X2_norm": math.sqrt(sum(v * v for v in x[1:]))})
        return StrategyOutput(v1, v2, diagnostics, guard=guard)


STRATEGY = TrailerTimeVaryingParking
