"""The simulator's ``cmd_vel`` input (docs/design.md, "Topics"): a unicycle-style command, as Nav2
and teleop_twist_keyboard publish it, turned into a drive command.

- Type: ``geometry_msgs/Twist`` by default; ``geometry_msgs/TwistStamped`` with the simulator
  parameter ``cmd_vel_stamped:=true``. A publisher of the other type is never matched by DDS, so it
  is named in a warning (once per publisher) pointing at the parameter.
- Mapping (unchanged from the TwistStamped days): ``linear.x`` is the drive velocity v1 (m/s),
  ``angular.z`` a yaw rate omega (rad/s), turned into the steering-angle set-point
  phi = atan(l omega / v1) (eq. (4), :func:`car_sim.vehicle.steering_for_yaw_rate`), clipped to the
  actuator's steering-angle limit and approached at its steering-rate limit. While |v1| <= 1e-6 m/s
  the steering is held (a car cannot turn on the spot). The other four components are ignored.
- Refused (dropped, counted as ``dropped_<reason>``, never integrated): a message with any
  non-finite component (``non_finite``), a set-point or speed beyond the input guard (the
  simulator's bounds), and in lockstep a plain Twist (``unstamped_cmd_vel``: it cannot say which
  state it answers; use realtime, or TwistStamped stamped with the state's time).
- Realtime: the stamp is not used (the command is the latest, as ``drive_cmd``). While a
  ``cmd_vel`` was accepted less than ``cmd_timeout`` (sim time) ago it overrides ``drive_cmd``:
  those are skipped (counted as ``drive_cmd_overridden``, not as drops), so a hand at the keyboard
  takes the car from a running controller and gives it back ``cmd_timeout`` after it stops.
"""
from __future__ import annotations

import math
from typing import Callable

from geometry_msgs.msg import Twist, TwistStamped

from car_common.contract import CMD_VEL
from car_common.ros.codecs import time_to_ns
from car_common.types import DriveCommand
from car_sim.stepper import LOCKSTEP, SimulatorCore
from car_sim.vehicle import steering_for_yaw_rate

TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
UNSTAMPED = "unstamped_cmd_vel"


def _components(twist: Twist) -> tuple[float, ...]:
    lin, ang = twist.linear, twist.angular
    return (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)


class CmdVelInput:
    """Subscribes ``cmd_vel`` on ``node`` and submits what it carries through ``submit(command,
    stamp_ns)``; drops go to ``core.drop`` (the simulator's counters)."""

    def __init__(self, node, core: SimulatorCore, stamped: bool, cmd_timeout_ns: int,
                 submit: Callable[[DriveCommand, int], None]) -> None:
        self.core = core
        self.stamped = stamped
        self.cmd_timeout_ns = cmd_timeout_ns
        self._submit = submit
        self._logger = node.get_logger()
        self._node = node
        self.accepted_at_ns: int | None = None   # sim time of the last cmd_vel accepted
        self.overridden = 0                        # drive_cmd skipped while cmd_vel holds the car
        self._warned: set[str] = set()
        msg_type = TwistStamped if stamped else Twist
        self.subscription = node.create_subscription(msg_type, CMD_VEL, self.on_message, 10)

    @property
    def type_name(self) -> str:
        return TWIST_STAMPED if self.stamped else TWIST

    def on_message(self, msg) -> None:
        """A Twist or TwistStamped: map, check, submit; never raises on bad content."""
        twist = msg.twist if self.stamped else msg
        try:
            values = _components(twist)
        except AttributeError:
            self.core.drop("malformed_cmd_vel")
            return
        if not all(math.isfinite(v) for v in values):
            self.core.drop("non_finite")
            return
        if self.core.mode == LOCKSTEP:
            if not self.stamped:
                self.core.drop(UNSTAMPED)
                self._warn_once(UNSTAMPED, "a plain Twist on cmd_vel cannot answer a lockstep state: dropped "
                                "(run the simulator with mode:=realtime, or publish TwistStamped with "
                                "cmd_vel_stamped:=true, stamped with the state's time)")
                return
            stamp_ns = time_to_ns(msg.header.stamp)
        else:
            stamp_ns = self.core.time_ns
        v1, yaw_rate = twist.linear.x, twist.angular.z
        vehicle = self.core.vehicle
        angle = steering_for_yaw_rate(v1, yaw_rate, vehicle.config.wheelbase)
        if angle is None:
            angle = vehicle.steering_setpoint  # cannot turn on the spot: hold the steering
        lim = vehicle.config.actuators.steering_angle_limit
        angle = max(-lim, min(lim, angle))
        accepted_before = self.core.accepted
        self._submit(DriveCommand(v1, 0.0, angle), stamp_ns)
        if self.core.accepted > accepted_before:
            self.accepted_at_ns = self.core.time_ns

    def overrides_drive_cmd(self) -> bool:
        """Realtime: True while a cmd_vel accepted less than cmd_timeout ago holds the car (the
        drive_cmd at hand is then skipped and counted)."""
        if self.core.mode == LOCKSTEP or self.accepted_at_ns is None:
            return False
        if self.core.time_ns - self.accepted_at_ns >= self.cmd_timeout_ns:
            return False
        self.overridden += 1
        return True

    def check_publishers(self) -> None:
        """Warn once per publisher of cmd_vel whose type this subscription cannot hear."""
        try:
            infos = self._node.get_publishers_info_by_topic(self.subscription.topic_name)
        except Exception:  # noqa: BLE001 - a graph query must never stop the simulator
            return
        for info in infos:
            other = info.topic_type
            if other == self.type_name:
                continue
            key = f"{info.node_namespace}/{info.node_name}:{other}"
            hint = "cmd_vel_stamped:=true" if other == TWIST_STAMPED else "cmd_vel_stamped:=false (the default)"
            self._warn_once(key, f"{info.node_name} publishes {other} on cmd_vel, but the simulator subscribes "
                            f"{self.type_name}: not heard; start the simulator with -p {hint}")

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self._logger.warning(text)
