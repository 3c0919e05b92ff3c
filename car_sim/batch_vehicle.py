"""N simulated cars advanced in lockstep with numpy (pure, no ROS): the batch twin of
:class:`car_sim.vehicle.Vehicle`.

Same model (eq. (4), rear drive), same zero-order hold, same integration (:func:`car_sim.integrate.integrate`:
the exact arc of :func:`car_sim.integrate.rear_drive_arc` when v2 == 0, else ``substeps`` RK4 steps), same
guards (steering-angle limit, non-finite state, workspace edge), evaluated elementwise over runs with the
same floating-point operation order as the scalar code. numpy's sin/cos/tan may differ from libm's in
the last bit, so the batch equals the scalar run to rounding (tests: final states to 1e-9), not bitwise.

Every actuator and sensing option of the rear-drive :class:`Vehicle` is simulated, per run:
``speed_limit``, ``steering_rate_limit``, ``steering_angle_limit``, ``drive_dead_zone``,
``steering_dead_zone``, ``understeer_gradient``, ``command_delay`` (a ring buffer of held commands),
``steering_time_constant`` (the first-order lag, its rate recomputed on every RK4 substep as
``Vehicle.step`` does), ``steering_backlash`` (the actuator angle and the play band,
:func:`car_sim.actuators.backlash_follow`), and the sensing noise, biases and quantisation
(:mod:`car_sim.batch_sensing`: each run's own seeded ``random.Random`` Gaussian stream, the same
numbers in the same order). Only models other than ``rear_drive`` are unsupported
(``unsupported_reason`` names them, and :mod:`car_tools.batch_run` then runs the scenario with the
scalar runner).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from car_common.bounds import DEFAULT_BOUNDS, Bounds
from car_sim.actuators import GRAVITY
from car_sim.batch_sensing import BatchSensor
from car_sim.vehicle import PHYSICAL_STEERING_LIMIT, VehicleConfig, initial_state_problem


def unsupported_reason(config: VehicleConfig) -> str:
    """'' when :class:`BatchVehicle` simulates ``config`` as :class:`Vehicle` does, else why not."""
    if config.model != "rear_drive":
        return f"model {config.model}"
    return ""


class BatchVehicle:
    """N cars (states ``[N, 4]``: x m, y m, theta rad, phi rad) stepped together under held commands.

    All runs share ``period`` (s) and ``substeps``; every other supported option may differ per run.
    """

    def __init__(self, configs: Sequence[VehicleConfig], initial_states: Sequence[Sequence[float]],
                 bounds: Bounds = DEFAULT_BOUNDS):
        if len(configs) != len(initial_states) or not configs:
            raise ValueError("need one vehicle config per initial state, at least one")
        for c, s in zip(configs, initial_states):
            c.validate()
            why = unsupported_reason(c)
            if why:
                raise ValueError(f"BatchVehicle cannot simulate {why}")
            problem = initial_state_problem(bounds, s)
            if len(s) != 4 or not all(math.isfinite(v) for v in s) or problem:
                raise ValueError(problem or f"initial_state must be 4 finite numbers, got {s!r}")
        substeps = {c.substeps for c in configs}
        if len(substeps) != 1:
            raise ValueError(f"runs of one batch must share substeps, got {sorted(substeps)}")
        self.substeps = substeps.pop()
        self.bounds = bounds
        col = lambda f: np.array([f(c) for c in configs], dtype=float)  # noqa: E731
        self.wheelbase = col(lambda c: c.wheelbase)
        self.speed_limit = col(lambda c: c.actuators.speed_limit)
        self.rate_limit = np.minimum(col(lambda c: c.actuators.steering_rate_limit), bounds.max_steering_rate)
        self.angle_limit = np.minimum(np.minimum(col(lambda c: c.actuators.steering_angle_limit),
                                                 PHYSICAL_STEERING_LIMIT), bounds.max_steering_angle)
        self.drive_dead_zone = col(lambda c: c.actuators.drive_dead_zone)
        self.steering_dead_zone = col(lambda c: c.actuators.steering_dead_zone)
        self.understeer = col(lambda c: c.actuators.understeer_gradient)
        self.command_delay = col(lambda c: c.actuators.command_delay)
        self.time_constant = col(lambda c: c.actuators.steering_time_constant)
        self.backlash = col(lambda c: c.actuators.steering_backlash)
        self.lagged = self.time_constant > 0
        self.has_backlash = self.backlash > 0
        self._lag_only = self.lagged & ~self.has_backlash
        self.state = np.array(initial_states, dtype=float).reshape(len(configs), 4)
        self.n = len(configs)
        self.steering_setpoint = self.state[:, 3].copy()   # Vehicle.steering_setpoint (lag model), rad
        self.actuator_angle = self.state[:, 3].copy()      # Vehicle.actuator_angle (backlash), rad
        self._lag_gain: tuple[float, np.ndarray] | None = None
        self.sensor = BatchSensor([c.noise for c in configs])
        self._delay_steps: np.ndarray | None = None
        self.guards = {"steering_singularity": np.zeros(self.n, dtype=np.int64),
                       "steering_angle_bound": np.zeros(self.n, dtype=np.int64),
                       "non_finite_state": np.zeros(self.n, dtype=np.int64),
                       "workspace_bound": np.zeros(self.n, dtype=np.int64)}

    def measure(self) -> np.ndarray:
        """The sensed states ``[N, 4]`` (:meth:`car_sim.vehicle.Vehicle.measure`'s x, y, theta, phi;
        a new array: the caller may change it), with each run's bias, seeded noise and quantisation."""
        return self.sensor.measure(self.state)

    # -- actuator chain (Vehicle._delayed, step) ----------------------------------------------
    def _delayed(self, v1: np.ndarray, v2: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
        """The commands after each run's transport delay (a STOP until the line has filled)."""
        if self._delay_steps is None:
            self._delay_steps = np.rint(self.command_delay / period).astype(np.int64)
            # Python's round() is half-to-even like np.rint, so the steps agree with Vehicle._delayed.
            depth = int(self._delay_steps.max(initial=0))
            self._line = np.zeros((depth + 1, self.n, 2))
            self._count = 0
        steps = self._delay_steps
        if not steps.any():
            return v1, v2
        depth = self._line.shape[0]
        k = self._count
        self._line[k % depth, :, 0] = v1
        self._line[k % depth, :, 1] = v2
        self._count = k + 1
        # Run i returns the command appended steps_i calls ago, or STOP while fewer were appended.
        idx = (k - steps) % depth
        out = self._line[idx, np.arange(self.n)]
        ready = k >= steps
        d1 = np.where(ready, out[:, 0], 0.0)
        d2 = np.where(ready, out[:, 1], 0.0)
        none = steps == 0
        return np.where(none, v1, d1), np.where(none, v2, d2)

    def step(self, v1_cmd: np.ndarray, v2_cmd: np.ndarray, period: float) -> np.ndarray:
        """Advance every run by ``period`` (s) under its held command (v1 m/s, v2 rad/s)."""
        v1_cmd, v2_cmd = self._delayed(np.asarray(v1_cmd, dtype=float), np.asarray(v2_cmd, dtype=float), period)
        v1 = np.maximum(-self.speed_limit, np.minimum(self.speed_limit, v1_cmd))
        v1 = np.where(np.abs(v1) < self.drive_dead_zone, 0.0, v1)
        v2 = np.where(np.abs(v2_cmd) < self.steering_dead_zone, 0.0, v2_cmd)
        wheelbase = np.where(self.understeer == 0.0, self.wheelbase,
                             self.wheelbase + self.understeer * v1 * v1 / GRAVITY)
        q0 = self.state
        phi = q0[:, 3]
        lim = self.angle_limit
        rate = self._respect_angle_limit(phi, self._clip_rate(v2))      # Vehicle._steering_rate, no lag
        setpoints = None
        if self.lagged.any():
            setpoints = self._setpoints(v2, period)
        if self.has_backlash.any():
            rate = np.where(self.has_backlash, self._backlash_rate(v2, setpoints, period), rate)
        if self._lag_only.any():
            q = self._integrate_lagged(q0, v1, rate, setpoints, wheelbase, period)
        else:
            q = self._integrate(q0, v1, rate, wheelbase, period)
        over = np.abs(q[:, 3]) > lim
        if over.any():
            self.guards["steering_singularity"] += over & (lim == PHYSICAL_STEERING_LIMIT)
            self.guards["steering_angle_bound"] += (over & (lim != PHYSICAL_STEERING_LIMIT)
                                                    & (lim == self.bounds.max_steering_angle))
            q[:, 3] = np.where(over, np.copysign(lim, q[:, 3]), q[:, 3])
        bad = ~np.all(np.isfinite(q), axis=1)
        w = self.bounds.workspace
        out = ~bad & ((np.abs(q[:, 0]) > w) | (np.abs(q[:, 1]) > w))
        self.guards["non_finite_state"] += bad
        self.guards["workspace_bound"] += out
        keep = bad | out
        if keep.any():
            q[keep] = q0[keep]
        self.state = q
        return q

    # -- steering lag and backlash (Vehicle._steering_rate, _backlash_rate) ----------------------
    def _clip_rate(self, rate: np.ndarray) -> np.ndarray:
        return np.maximum(-self.rate_limit, np.minimum(self.rate_limit, rate))

    def _respect_angle_limit(self, phi: np.ndarray, rate: np.ndarray) -> np.ndarray:
        lim = self.angle_limit
        if not np.any(np.abs(phi) >= lim):   # no run at its limit (the common case): nothing to hold
            return rate
        return np.where(((phi >= lim) & (rate > 0)) | ((phi <= -lim) & (rate < 0)), 0.0, rate)

    def _setpoints(self, v2: np.ndarray, period: float) -> list[np.ndarray]:
        """The lag's set-point after each RK4 substep (it integrates the rate command over h);
        the last one is kept. Only the lagged runs read it (the scalar never reads it otherwise)."""
        h = period / self.substeps
        sp, out = self.steering_setpoint, []
        for _ in range(self.substeps):
            sp = sp + v2 * h
            out.append(sp)
        self.steering_setpoint = sp
        return out

    def _lag_rate(self, setpoint: np.ndarray, angle: np.ndarray, h: float) -> np.ndarray:
        """The exact first-order response over ``h`` to a held set-point, as a held rate (before the
        angle limit): ``(setpoint - angle) (1 - exp(-h / tau)) / h``, clipped to the rate limit."""
        if self._lag_gain is None or self._lag_gain[0] != h:
            gain = [-math.expm1(-h / t) if t > 0 else 0.0 for t in self.time_constant.tolist()]
            self._lag_gain = (h, np.array(gain))
        return self._clip_rate((setpoint - angle) * self._lag_gain[1] / h)

    def _backlash_rate(self, v2: np.ndarray, setpoints: list[np.ndarray] | None, period: float) -> np.ndarray:
        """Move each actuator through the chain (rate limit, lag, angle limit) and return the wheel
        rate (rad/s, held over ``period``) that takes phi to where the play band leaves it."""
        a = self.actuator_angle
        moved = a + self._respect_angle_limit(a, self._clip_rate(v2)) * period
        if setpoints is not None:
            h = period / self.substeps
            b = a
            for sp in setpoints:
                b = b + self._respect_angle_limit(b, self._lag_rate(sp, b, h)) * h
            moved = np.where(self.lagged, b, moved)
        lim = self.angle_limit
        moved = np.maximum(-lim, np.minimum(lim, moved))
        self.actuator_angle = np.where(self.has_backlash, moved, a)
        phi = self.state[:, 3]
        half = 0.5 * self.backlash       # car_sim.actuators.backlash_follow, elementwise
        wheel = np.where(moved - phi > half, moved - half, np.where(moved - phi < -half, moved + half, phi))
        wheel = np.maximum(-lim, np.minimum(lim, wheel))
        return (wheel - phi) / period

    def _integrate_lagged(self, q: np.ndarray, v1: np.ndarray, rate: np.ndarray, setpoints: list[np.ndarray],
                          wheelbase: np.ndarray, period: float) -> np.ndarray:
        """The lagged runs (no backlash): the rate recomputed on every RK4 substep from the substep's
        phi (``Vehicle.step``'s lag branch, never the arc); the other runs as :meth:`_integrate`."""
        lag = self._lag_only
        h = period / self.substeps
        z = np.ascontiguousarray(q.T)
        for sp in setpoints:
            v2 = np.where(lag, self._respect_angle_limit(z[3], self._lag_rate(sp, z[3], h)), rate)
            z = _rk4(z, v1, v2, wheelbase, h)
        out = z.T
        arc = ~lag & (rate == 0.0)
        if arc.any():
            out = np.where(arc[:, None], _arc(q, v1, wheelbase, period), out)
        return out

    def _integrate(self, q: np.ndarray, v1: np.ndarray, v2: np.ndarray, wheelbase: np.ndarray,
                   duration: float) -> np.ndarray:
        """:func:`car_sim.integrate.integrate` per run: the exact arc where v2 == 0, else RK4."""
        arc = v2 == 0.0
        any_arc = bool(arc.any())
        if any_arc and bool(arc.all()):
            return _arc(q, v1, wheelbase, duration)
        z = np.ascontiguousarray(q.T)
        h = duration / self.substeps
        for _ in range(self.substeps):
            z = _rk4(z, v1, v2, wheelbase, h)
        out = z.T
        if any_arc:   # both branches on every run, each run's own selected (cheaper than masking)
            out = np.where(arc[:, None], _arc(q, v1, wheelbase, duration), out)
        return out


def _f(z: np.ndarray, v1: np.ndarray, v2: np.ndarray, wheelbase: np.ndarray) -> np.ndarray:
    """Eq. (4), :func:`car_sim.models.rear_drive`, elementwise: the derivatives ``[4, N]`` of the
    states ``z`` [4, N] (rows x, y, theta, phi)."""
    k = np.empty_like(z)
    np.multiply(np.cos(z[2]), v1, out=k[0])
    np.multiply(np.sin(z[2]), v1, out=k[1])
    np.multiply(np.tan(z[3]) / wheelbase, v1, out=k[2])
    k[3] = v2
    return k


def _rk4(z: np.ndarray, v1: np.ndarray, v2: np.ndarray, wheelbase: np.ndarray, h: float) -> np.ndarray:
    """:func:`car_sim.integrate.rk4_step` on the states ``z`` [4, N], elementwise, in the same
    operation order (``x + 0.5 * h * k[0]`` is ``x + (0.5 h) k[0]``: one array operation per stage
    for all four rows)."""
    k1 = _f(z, v1, v2, wheelbase)
    k2 = _f(z + 0.5 * h * k1, v1, v2, wheelbase)
    k3 = _f(z + 0.5 * h * k2, v1, v2, wheelbase)
    k4 = _f(z + h * k3, v1, v2, wheelbase)
    s = h / 6.0
    return z + s * (k1 + 2 * k2 + 2 * k3 + k4)


def _arc(q: np.ndarray, v1: np.ndarray, wheelbase: np.ndarray, h: float) -> np.ndarray:
    """:func:`car_sim.integrate.rear_drive_arc`, elementwise (both branches, then selected)."""
    x, y, th, ph = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    w = np.tan(ph) / wheelbase * v1
    dth = w * h
    small = np.abs(dth) < 1e-9
    mid = th + 0.5 * dth
    with np.errstate(divide="ignore", invalid="ignore"):
        r = v1 / w
        xa = x + r * (np.sin(th + dth) - np.sin(th))
        ya = y - r * (np.cos(th + dth) - np.cos(th))
    xs = x + v1 * h * np.cos(mid)
    ys = y + v1 * h * np.sin(mid)
    return np.column_stack((np.where(small, xs, xa), np.where(small, ys, ya), th + dth, ph))
