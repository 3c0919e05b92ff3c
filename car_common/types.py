"""The plain values that cross every layer: the car's state, a drive command and a measurement
(pure; the chapter's symbols in the comments)."""
from __future__ import annotations

import math
from dataclasses import dataclass

#: The configuration q = (x, y, theta, phi) of eq. (4): rear-axle midpoint x, y (m), heading theta
#: (rad), steering angle phi (rad).
State = tuple[float, float, float, float]


@dataclass(frozen=True)
class DriveCommand:
    """A drive command in the chapter's inputs: ``drive_velocity`` v1 (m/s) and either
    ``steering_rate`` v2 (rad/s) or a ``steering_angle`` set-point (rad)."""

    drive_velocity: float
    steering_rate: float = 0.0
    steering_angle: float | None = None

    def is_finite(self) -> bool:
        values = [self.drive_velocity, self.steering_rate]
        if self.steering_angle is not None:
            values.append(self.steering_angle)
        return all(math.isfinite(v) for v in values)


STOP = DriveCommand(0.0, 0.0)


@dataclass(frozen=True)
class Measurement:
    """What the sensors report: noisy pose and steering, exact rates and wheel angle."""

    x: float
    y: float
    theta: float
    phi: float
    drive_velocity: float   # v1 applied, m/s
    steering_rate: float    # phi' applied, rad/s
    yaw_rate: float         # theta', rad/s
    rear_wheel_angle: float  # rad
    hitches: tuple[float, ...] = ()      # beta_i = theta_{i-1} - theta_i of towed trailers, rad (exact)
    hitch_rates: tuple[float, ...] = ()  # beta_i', rad/s
