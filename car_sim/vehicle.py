"""The simulated car: a kinematic model plus actuator and sensing non-idealities (pure, no ROS).

Every option is off by default so the chapter's simulations reproduce exactly; ``REALISTIC``
switches them all on at plausible values for a small car-like robot.
"""
from __future__ import annotations

import math
import random
from collections import Counter, deque
from dataclasses import dataclass, field, replace

from car_common.bounds import DEFAULT_BOUNDS, STEERING_ANGLE_BOUND, WORKSPACE_BOUND, Bounds, state_problem
from car_common.trailer_geometry import heading_rates, hitch_angles
from car_common.types import STOP, DriveCommand, Measurement, State
from car_sim.actuators import backlash_follow, dead_zone, understeer_wheelbase
from car_sim.integrate import integrate, rk4_step
from car_sim.models import get_model
from car_sim.sensing import quantise
from car_sim.trailers import trailer_rk4

INF = math.inf
#: The model's own singularity: tan(phi) is unbounded at phi = +-pi/2 (eq. 4). Even the ideal car
#: keeps |phi| <= this, and reports when it had to (``Vehicle.guards``).
PHYSICAL_STEERING_LIMIT = 0.5 * math.pi - 1e-3
#: Most trailers a car may tow, and the longest trailer (hitch to axle), m.
MAX_TRAILERS = 5
MAX_TRAILER_LENGTH = 100.0
#: Guard counted (``Vehicle.guards``) on every step that ends with some |beta_i| >= pi/2 (jackknife).
JACKKNIFE = "jackknife"


@dataclass(frozen=True)
class ActuatorOptions:
    """Actuator non-idealities; defaults are ideal (the chapter's kinematic model)."""

    steering_angle_limit: float = INF   # |phi| bound, rad
    steering_rate_limit: float = INF    # |phi'| bound, rad/s
    speed_limit: float = INF            # |v1| bound, m/s
    steering_time_constant: float = 0.0  # first-order steering lag, s (0: ideal)
    command_delay: float = 0.0          # transport delay of drive commands, s
    steering_backlash: float = 0.0      # play band width b between actuator and wheel, rad (a reversal loses b)
    steering_dead_zone: float = 0.0     # steering-rate commands |v2| below this do nothing, rad/s
    drive_dead_zone: float = 0.0        # drive commands |v1| below this do nothing, m/s
    understeer_gradient: float = 0.0    # K_us: curvature tan(phi) / (l + K_us v1^2 / g), rad (per g)


@dataclass(frozen=True)
class NoiseOptions:
    """Sensing non-idealities: seeded Gaussian odometry noise, a constant bias on each measured
    state and quantisation; defaults are exact. A reading is quantise(true + bias + noise)."""

    position_std: float = 0.0  # m
    heading_std: float = 0.0   # rad
    steering_std: float = 0.0  # rad
    seed: int = 0
    x_bias: float = 0.0        # constant offset of the measured x, m
    y_bias: float = 0.0        # constant offset of the measured y, m
    heading_bias: float = 0.0  # constant offset of the measured theta, rad
    steering_bias: float = 0.0  # constant offset of the measured phi, rad
    position_resolution: float = 0.0  # quantisation step of measured x and y, m (0: none)
    heading_resolution: float = 0.0   # quantisation step of measured theta, rad (0: none)
    steering_resolution: float = 0.0  # quantisation step of measured phi, rad (0: none)


@dataclass(frozen=True)
class VehicleConfig:
    """What the simulated car is. SI units."""

    wheelbase: float = 1.0          # l, m
    model: str = "rear_drive"       # rear_drive | front_drive | unicycle
    wheel_radius: float = 0.3       # rear wheel radius for joint_states, m
    substeps: int = 4               # RK4 substeps per control period
    actuators: ActuatorOptions = field(default_factory=ActuatorOptions)
    noise: NoiseOptions = field(default_factory=NoiseOptions)
    #: d_1..d_N (m): lengths of the towed on-axle trailers, hitch to axle (car_sim.trailers); () = none
    trailers: tuple[float, ...] = ()

    def validate(self) -> None:
        """Raise ValueError naming the first invalid field and its valid range."""
        trailers_problem(self.trailers, self.model)
        checks = [
            ("wheelbase", self.wheelbase, self.wheelbase > 0 and math.isfinite(self.wheelbase), "> 0 m"),
            ("wheel_radius", self.wheel_radius, self.wheel_radius > 0 and math.isfinite(self.wheel_radius), "> 0 m"),
            ("substeps", self.substeps, isinstance(self.substeps, int) and 1 <= self.substeps <= 1000, "1..1000"),
            ("steering_angle_limit", self.actuators.steering_angle_limit,
             0 < self.actuators.steering_angle_limit <= INF and (
                 self.actuators.steering_angle_limit < math.pi / 2 or self.actuators.steering_angle_limit == INF),
             "(0, pi/2) rad or inf"),
            ("steering_rate_limit", self.actuators.steering_rate_limit, self.actuators.steering_rate_limit > 0,
             "> 0 rad/s or inf"),
            ("speed_limit", self.actuators.speed_limit, self.actuators.speed_limit > 0, "> 0 m/s or inf"),
            ("steering_time_constant", self.actuators.steering_time_constant,
             0 <= self.actuators.steering_time_constant < INF, "[0, inf) s"),
            ("command_delay", self.actuators.command_delay, 0 <= self.actuators.command_delay < INF, "[0, inf) s"),
            ("position_std", self.noise.position_std, 0 <= self.noise.position_std < INF, "[0, inf) m"),
            ("heading_std", self.noise.heading_std, 0 <= self.noise.heading_std < INF, "[0, inf) rad"),
            ("steering_std", self.noise.steering_std, 0 <= self.noise.steering_std < INF, "[0, inf) rad"),
        ]
        a, n = self.actuators, self.noise
        for name, value, unit in (("steering_backlash", a.steering_backlash, "rad"),
                                  ("steering_dead_zone", a.steering_dead_zone, "rad/s"),
                                  ("drive_dead_zone", a.drive_dead_zone, "m/s"),
                                  ("understeer_gradient", a.understeer_gradient, "rad"),
                                  ("position_resolution", n.position_resolution, "m"),
                                  ("heading_resolution", n.heading_resolution, "rad"),
                                  ("steering_resolution", n.steering_resolution, "rad")):
            checks.append((name, value, 0 <= value < INF, f"[0, inf) {unit}"))
        for name, value, unit in (("x_bias", n.x_bias, "m"), ("y_bias", n.y_bias, "m"),
                                  ("heading_bias", n.heading_bias, "rad"), ("steering_bias", n.steering_bias, "rad")):
            checks.append((name, value, math.isfinite(value), f"finite {unit}"))
        for name, value, ok, valid in checks:
            if not ok:
                raise ValueError(f"{name} must be {valid}, got {value!r}")
        get_model(self.model)


#: A small car-like robot (wheelbase 0.3-1 m, hobby-grade steering servo, wheel odometry or a
#: motion-capture pose): steering limited to 0.6 rad (34 deg) at 1.5 rad/s with a 50 ms servo lag
#: and 5 mrad (0.3 deg) of gear play, v2 below 0.01 rad/s and v1 below 0.01 m/s lost in the
#: dead zones, 2 m/s top speed, 20 ms command latency, understeer gradient 0.05 rad/g (3 deg/g,
#: a passenger car's 2-4 deg/g, Gillespie 1992 ch. 6; at 1 m/s it adds 5 mm to l).
REALISTIC_ACTUATORS = ActuatorOptions(steering_angle_limit=0.6, steering_rate_limit=1.5, speed_limit=2.0,
                                      steering_time_constant=0.05, command_delay=0.02,
                                      steering_backlash=0.005, steering_dead_zone=0.01, drive_dead_zone=0.01,
                                      understeer_gradient=0.05)
#: Odometry noise 5 mm / 2 mrad / 2 mrad, biases 5 mm in x, -5 mm in y, 2 mrad in heading (a
#: misaligned IMU) and 2 mrad in steering (servo trim), readings quantised to 1 mm and 1 mrad
#: (a 12-bit steering encoder over 2 pi resolves 1.5 mrad).
REALISTIC_NOISE = NoiseOptions(position_std=0.005, heading_std=0.002, steering_std=0.002, seed=1,
                               x_bias=0.005, y_bias=-0.005, heading_bias=0.002, steering_bias=0.002,
                               position_resolution=0.001, heading_resolution=0.001, steering_resolution=0.001)


def realistic(config: VehicleConfig) -> VehicleConfig:
    """``config`` with every non-ideality on (the "realistic" profile)."""
    return replace(config, actuators=REALISTIC_ACTUATORS, noise=REALISTIC_NOISE)


def trailers_problem(trailers, model: str = "rear_drive") -> None:
    """Raise ValueError unless ``trailers`` is 0 to :data:`MAX_TRAILERS` lengths in (0, 100] m, towed
    by the ``rear_drive`` model (the trailer model of car_sim.trailers is written for eq. (4))."""
    lengths = list(trailers)
    if len(lengths) > MAX_TRAILERS or not all(
            isinstance(d, (int, float)) and not isinstance(d, bool) and 0 < d <= MAX_TRAILER_LENGTH for d in lengths):
        raise ValueError(f"trailers must be 0 to {MAX_TRAILERS} lengths, each in (0, {MAX_TRAILER_LENGTH:g}] m, "
                         f"got {lengths!r}")
    if lengths and model != "rear_drive":
        raise ValueError(f"trailers need model rear_drive (the N-trailer model extends eq. (4)), got model {model!r}")


def full_state(state, trailers) -> tuple[float, ...]:
    """``state`` (4 values, or 4 + N with the trailer headings) as the 4 + N state: with 4 values the
    trailers start aligned with the car (theta_i = theta)."""
    values = tuple(float(v) for v in state)
    n = len(trailers)
    if len(values) == 4 and n:
        return values + (values[2],) * n
    if len(values) != 4 + n:
        raise ValueError(f"initial_state must be 4 values [x, y, theta, phi] or {4 + n} with the headings of the "
                         f"{n} trailers [x, y, theta, phi, theta_1..theta_{n}], got {len(values)}")
    return values


def steering_for_yaw_rate(drive_velocity: float, yaw_rate: float, wheelbase: float) -> float | None:
    """The steering angle that gives ``yaw_rate`` (rad/s) at ``drive_velocity`` (m/s) under eq. (4),
    theta' = tan(phi)/l v1: phi = atan(l theta' / v1). None when the car (almost) stands still,
    where no steering angle turns it (a car cannot turn on the spot)."""
    if abs(drive_velocity) <= 1e-6:
        return None
    return math.atan(wheelbase * yaw_rate / drive_velocity)


def initial_state_problem(bounds: Bounds, state) -> str:
    """'' when ``state`` [x, y, theta, phi] is within ``bounds``, else the refusal (naming the range)."""
    if state_problem(bounds, *state):
        return (f"initial_state must be [x, y, theta, phi] with |x|, |y| <= {bounds.workspace:g} m (workspace) and "
                f"|phi| <= {bounds.max_steering_angle:g} rad (max_steering_angle), got {list(state)!r}")
    return ""


class Vehicle:
    """A car that integrates held commands over control periods (zero-order hold).

    ``step(command, period)`` applies the actuator chain (delay, speed/rate/angle limits, steering
    lag) and integrates the model with RK4 substeps (or the exact arc when the steering is still).

    The physical ``bounds`` (:mod:`car_common.bounds`) hold for the state at all times: |phi| never
    exceeds ``max_steering_angle`` (guard ``steering_angle_bound`` when that bound, not the model's
    own singularity, acted), the applied steering rate never exceeds ``max_steering_rate`` (a
    steering-angle set-point is approached at that rate at most), and at the workspace edge the car
    stops: a step that would leave ``|x|, |y| <= workspace`` is not taken, the car stays where it
    was with v1 = v2 = 0 (guard ``workspace_bound``). With the default bounds none of this acts in
    the chapter's scenarios.
    """

    def __init__(self, config: VehicleConfig, initial_state: State, bounds: Bounds = DEFAULT_BOUNDS):
        config.validate()
        n = len(config.trailers)
        if len(initial_state) not in (4, 4 + n) or not all(math.isfinite(v) for v in initial_state):
            size = "4" if not n else f"4 or {4 + n}"
            raise ValueError(f"initial_state must be {size} finite numbers [x, y, theta, phi"
                             f"{', theta_1..theta_N' if n else ''}], got {initial_state!r}")
        problem = initial_state_problem(bounds, initial_state[:4])
        if problem:
            raise ValueError(problem)
        self.config = config
        self.bounds = bounds
        self._f = get_model(config.model)
        self._angle_limit = min(config.actuators.steering_angle_limit, PHYSICAL_STEERING_LIMIT,
                                bounds.max_steering_angle)
        self._rate_limit = min(config.actuators.steering_rate_limit, bounds.max_steering_rate)
        self.guards: Counter[str] = Counter()  # singularity guards that acted, by name
        self.trailers = tuple(float(d) for d in config.trailers)
        self.reset(initial_state)

    def reset(self, state: State) -> None:
        """Put the car at ``state`` (4 values, or 4 + N: with 4 the trailers line up behind the car)."""
        self.state: State = full_state(state, self.trailers)  # type: ignore[assignment]
        self.steering_setpoint = self.state[3]  # integrated steering command (lag model), rad
        self.actuator_angle = self.state[3]  # steering actuator angle (differs from phi by the backlash), rad
        self.rear_wheel_angle = 0.0
        self.applied = STOP
        self.applied_steering_rate = 0.0
        self._delay_line: deque[DriveCommand] = deque()
        self._rng = random.Random(self.config.noise.seed)

    # -- actuator chain ---------------------------------------------------------------------
    def _delayed(self, command: DriveCommand, period: float) -> DriveCommand:
        delay_steps = int(round(self.config.actuators.command_delay / period))
        if delay_steps == 0:
            return command
        self._delay_line.append(command)
        if len(self._delay_line) <= delay_steps:
            return STOP
        return self._delay_line.popleft()

    def _steering_rate(self, command: DriveCommand, phi: float, period: float) -> float:
        """The steering rate the actuator produces this period (before the angle limit)."""
        act = self.config.actuators
        if command.steering_angle is not None:
            self.steering_setpoint = command.steering_angle
        else:
            self.steering_setpoint += command.steering_rate * period
        if act.steering_time_constant > 0:
            # Exact first-order response over ``period`` to a held set-point, as a held rate.
            tau = act.steering_time_constant
            rate = (self.steering_setpoint - phi) * -math.expm1(-period / tau) / period
        elif command.steering_angle is not None:
            rate = (command.steering_angle - phi) / period
        else:
            rate = command.steering_rate
        return max(-self._rate_limit, min(self._rate_limit, rate))

    def step(self, command: DriveCommand, period: float) -> State:
        """Advance by ``period`` (s) under ``command``; returns the new state."""
        act = self.config.actuators
        command = self._delayed(command, period)
        v1 = max(-act.speed_limit, min(act.speed_limit, command.drive_velocity))
        if act.drive_dead_zone > 0:
            v1 = dead_zone(v1, act.drive_dead_zone)
        if act.steering_dead_zone > 0 and command.steering_angle is None:
            command = DriveCommand(command.drive_velocity, dead_zone(command.steering_rate, act.steering_dead_zone))
        wheelbase = understeer_wheelbase(self.config.wheelbase, v1, act.understeer_gradient)
        lagged = act.steering_time_constant > 0
        if act.steering_backlash > 0:
            v2 = self._backlash_rate(command, v1, period)
            q = self._integrate(v1, v2, wheelbase, period)
        elif not lagged:
            v2 = self._steering_rate(command, self.state[3], period)
            v2 = self._respect_angle_limit(self.state[3], v2)
            q = self._integrate(v1, v2, wheelbase, period)
        else:
            # The lag couples phi' to phi: recompute the rate on every substep.
            h = period / self.config.substeps
            q = self.state
            target_rate = command.steering_rate
            for i in range(self.config.substeps):
                sub = command if command.steering_angle is not None else DriveCommand(v1, target_rate)
                v2 = self._steering_rate(sub, q[3], h)
                v2 = self._respect_angle_limit(q[3], v2)
                q = (trailer_rk4(q, v1, v2, wheelbase, self.trailers, h, 1) if self.trailers
                     else rk4_step(self._f, q, v1, v2, wheelbase, h))
            v2 = (q[3] - self.state[3]) / period
        lim = self._angle_limit
        if abs(q[3]) > lim:
            if lim == PHYSICAL_STEERING_LIMIT:
                self.guards["steering_singularity"] += 1
            elif lim == self.bounds.max_steering_angle:
                self.guards[STEERING_ANGLE_BOUND] += 1
            q = (q[0], q[1], q[2], math.copysign(lim, q[3]), *q[4:])
        if not all(math.isfinite(v) for v in q):
            # A finite command can still overflow (an absurd speed): never let it into the state.
            self.guards["non_finite_state"] += 1
            self.applied = STOP
            self.applied_steering_rate = 0.0
            return self.state
        workspace = self.bounds.workspace
        if abs(q[0]) > workspace or abs(q[1]) > workspace:
            # The workspace edge: the car stops where it was (never a state outside the bounds).
            self.guards[WORKSPACE_BOUND] += 1
            self.applied = STOP
            self.applied_steering_rate = 0.0
            return self.state
        self.applied = DriveCommand(v1, v2)
        self.applied_steering_rate = v2
        self.rear_wheel_angle += v1 * period / self.config.wheel_radius
        self.state = q
        if self.trailers and any(abs(b) >= 0.5 * math.pi for b in self.hitch_angles()):
            self.guards[JACKKNIFE] += 1
        return q

    def _integrate(self, v1: float, v2: float, wheelbase: float, period: float):
        """The model over ``period`` with (v1, v2) held: eq. (4) (car_sim.integrate) for the car alone,
        the car with its trailers in RK4 (car_sim.trailers) when it tows."""
        if self.trailers:
            return trailer_rk4(self.state, v1, v2, wheelbase, self.trailers, period, self.config.substeps)
        return integrate(self._f, self.state, v1, v2, wheelbase, period, self.config.substeps)

    def hitch_angles(self) -> tuple[float, ...]:
        """beta_i = theta_{i-1} - theta_i (rad) of the true state, i = 1..N (car_common.trailer_geometry)."""
        return hitch_angles(self.state[2], self.state[4:])

    def hitch_rates(self) -> tuple[float, ...]:
        """beta_i' (rad/s) under the applied inputs (the trailer model, car_sim.trailers)."""
        act = self.config.actuators
        v1 = self.applied.drive_velocity
        wheelbase = understeer_wheelbase(self.config.wheelbase, v1, act.understeer_gradient)
        rates = heading_rates(self.state[2], self.state[3], self.state[4:], v1, wheelbase, self.trailers)
        return tuple(a - b for a, b in zip(rates[:-1], rates[1:]))

    def _backlash_rate(self, command: DriveCommand, v1: float, period: float) -> float:
        """Move the actuator through the chain (rate limit, lag, angle limit) and return the wheel
        rate (rad/s, held over ``period``) that takes phi to where the backlash leaves it."""
        a = self.actuator_angle
        if self.config.actuators.steering_time_constant > 0:
            h = period / self.config.substeps
            sub = command if command.steering_angle is not None else DriveCommand(v1, command.steering_rate)
            for _ in range(self.config.substeps):
                a += self._respect_angle_limit(a, self._steering_rate(sub, a, h)) * h
        else:
            a += self._respect_angle_limit(a, self._steering_rate(command, a, period)) * period
        lim = self._angle_limit
        a = max(-lim, min(lim, a))
        self.actuator_angle = a
        phi = self.state[3]
        wheel = max(-lim, min(lim, backlash_follow(phi, a, self.config.actuators.steering_backlash)))
        return (wheel - phi) / period

    def _respect_angle_limit(self, phi: float, rate: float) -> float:
        lim = self._angle_limit
        if (phi >= lim and rate > 0) or (phi <= -lim and rate < 0):
            return 0.0
        return rate

    # -- sensing ----------------------------------------------------------------------------
    def measure(self) -> Measurement:
        """The sensed state: quantise(true + bias + seeded Gaussian noise) for x, y, theta, phi. The
        hitch angles (and their rates) are measured exactly: no noise, bias or quantisation."""
        x, y, th, ph = self.state[:4]
        n = self.config.noise
        if n.x_bias or n.y_bias or n.heading_bias or n.steering_bias:  # (never turns an exact -0.0 into 0.0)
            x, y, th, ph = x + n.x_bias, y + n.y_bias, th + n.heading_bias, ph + n.steering_bias
        if n.position_std > 0:
            x += self._rng.gauss(0.0, n.position_std)
            y += self._rng.gauss(0.0, n.position_std)
        if n.heading_std > 0:
            th += self._rng.gauss(0.0, n.heading_std)
        if n.steering_std > 0:
            ph += self._rng.gauss(0.0, n.steering_std)
        x, y = quantise(x, n.position_resolution), quantise(y, n.position_resolution)
        th, ph = quantise(th, n.heading_resolution), quantise(ph, n.steering_resolution)
        v1 = self.applied.drive_velocity
        wheelbase = understeer_wheelbase(self.config.wheelbase, v1, self.config.actuators.understeer_gradient)
        if self.config.model == "front_drive":
            yaw_rate = math.sin(self.state[3]) / wheelbase * v1
        else:
            yaw_rate = math.tan(self.state[3]) / wheelbase * v1
        if self.trailers:
            return Measurement(x, y, th, ph, v1, self.applied_steering_rate, yaw_rate, self.rear_wheel_angle,
                               self.hitch_angles(), self.hitch_rates())
        return Measurement(x, y, th, ph, v1, self.applied_steering_rate, yaw_rate, self.rear_wheel_angle)
