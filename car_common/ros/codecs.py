"""The wire codecs of the topic contract (docs/design.md, "Topics"): the one module to use for
turning the simulator's and the controller's numbers into messages and back.

- ``odom`` (nav_msgs/Odometry): rear-axle midpoint in ``odom``, child ``base_link``;
  twist.linear.x = v1, twist.angular.z = theta'.
- ``joint_states`` (sensor_msgs/JointState): ``steering`` (position phi, velocity phi'),
  ``rear_wheel`` (angle, rate), and for a car towing N trailers ``hitch_1..hitch_N`` (hitch angles
  beta_i = theta_{i-1} - theta_i and their rates, rad, rad/s); same stamp as ``odom``.
- ``drive_cmd`` (sensor_msgs/JointState): names ``[drive, steering]``, velocity ``[v1, v2]``;
  when ``position`` is non-empty its ``steering`` entry is a steering-angle set-point (rad) and the
  steering velocity is ignored. Stamped with the time of the state it answers.

The hot path (1 kHz) reads and writes the serialized messages (CDR) directly, without building
Python message objects: rclpy's deserialisation of a ``nav_msgs/Odometry`` into nested Python
objects (two 36-element covariances, a dozen sub-messages) costs more than the control law itself.
The layout is the plain CDR of ROS 2 (XCDR1, 4-byte encapsulation header, primitives aligned to
their size relative to the payload); :mod:`test.test_state_wire` checks every decoder and encoder
against ``rclpy.serialization``. Its two interfaces:

- :class:`WorldWire` (the simulator): encode a measurement as odom, joint_states and /clock;
  decode a drive command.
- :class:`ControlWire` (the controller): decode odom and joint_states, the state (x, y, theta, phi)
  of a pair with the same stamp; encode a drive command.

The message builders and parsers (``make_odom``, ``make_drive_cmd``, ``parse_drive_cmd``, ...) are
for tests and tools. Decoders and parsers never raise on bad input: they return ``None`` and a
reason, so nodes drop and count. Time is carried as integer nanoseconds everywhere, so stamps
compare exactly.
"""
from __future__ import annotations

import math
import struct
from typing import NamedTuple, Sequence

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from car_common.contract import BASE_FRAME, DRIVE_JOINT, ODOM_FRAME, REAR_WHEEL_JOINT, STEERING_JOINT, hitch_joint_names
from car_common.frames import quaternion_to_yaw, yaw_to_quaternion
from car_common.hitch_joints import hitch_positions, hitch_problem
from car_common.types import DriveCommand, Measurement, State

NON_FINITE = "non-finite value"
DRIVE = DRIVE_JOINT
STEERING = STEERING_JOINT
REAR_WHEEL = REAR_WHEEL_JOINT
_HEADER = 4  # encapsulation: 2 bytes representation id, 2 bytes options


# -- CDR decoders: the hot-path fields of a serialized message ---------------------------------

class OdomPose(NamedTuple):
    stamp_ns: int
    x: float
    y: float
    qx: float
    qy: float
    qz: float
    qw: float


class JointStateFields(NamedTuple):
    stamp_ns: int
    name: list[str]
    position: list[float]
    velocity: list[float]


def _endian(data: bytes) -> str | None:
    if len(data) < _HEADER + 8:
        return None
    kind = data[1]
    if data[0] != 0 or kind not in (0, 1):
        return None
    return "<" if kind == 1 else ">"


def _string_end(data: bytes, e: str, o: int) -> int:
    """Offset (relative to the payload) just past the CDR string at ``o``."""
    o = (o + 3) & ~3
    (n,) = struct.unpack_from(e + "I", data, _HEADER + o)
    if _HEADER + o + 4 + n > len(data):
        raise struct.error("string past the end")
    return o + 4 + n


def _doubles(data: bytes, e: str, o: int) -> tuple[list[float], int]:
    o = (o + 3) & ~3
    (n,) = struct.unpack_from(e + "I", data, _HEADER + o)
    o += 4
    if n == 0:
        return [], o
    o = (o + 7) & ~7
    values = list(struct.unpack_from(f"{e}{n}d", data, _HEADER + o))
    return values, o + 8 * n


def decode_odom(data: bytes) -> OdomPose | None:
    """Stamp and pose of a serialized ``nav_msgs/Odometry``."""
    e = _endian(data)
    if e is None:
        return None
    try:
        sec, nanosec = struct.unpack_from(e + "iI", data, _HEADER)
        o = _string_end(data, e, 8)      # header.frame_id
        o = _string_end(data, e, o)      # child_frame_id
        o = (o + 7) & ~7
        x, y, _z, qx, qy, qz, qw = struct.unpack_from(e + "7d", data, _HEADER + o)
    except struct.error:
        return None
    return OdomPose(sec * 1_000_000_000 + nanosec, x, y, qx, qy, qz, qw)


def decode_joint_state(data: bytes) -> JointStateFields | None:
    """Stamp, names, positions and velocities of a serialized ``sensor_msgs/JointState``."""
    e = _endian(data)
    if e is None:
        return None
    try:
        sec, nanosec = struct.unpack_from(e + "iI", data, _HEADER)
        o = _string_end(data, e, 8)      # header.frame_id
        o = (o + 3) & ~3
        (count,) = struct.unpack_from(e + "I", data, _HEADER + o)
        o += 4
        if count > len(data):
            return None
        names = []
        for _ in range(count):
            o = (o + 3) & ~3
            (n,) = struct.unpack_from(e + "I", data, _HEADER + o)
            start = _HEADER + o + 4
            if n == 0 or start + n > len(data):
                return None
            names.append(data[start:start + n - 1].decode("utf-8", "replace"))
            o += 4 + n
        position, o = _doubles(data, e, o)
        velocity, o = _doubles(data, e, o)
    except struct.error:
        return None
    return JointStateFields(sec * 1_000_000_000 + nanosec, names, position, velocity)


# -- CDR encoders: fixed-layout messages written into a template made by rclpy ------------------

class OdomEncoder:
    """Serialized ``nav_msgs/Odometry`` with fixed frame ids: stamp, planar pose, v1 and yaw rate
    written into a template made by rclpy (so every other byte is rclpy's own)."""

    def __init__(self, frame_id: str, child_frame_id: str):
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = frame_id, child_frame_id
        self._buf = bytearray(serialize_message(msg))
        e = _endian(bytes(self._buf))
        if e != "<":
            raise RuntimeError("expected little-endian CDR from rclpy")
        o = _string_end(self._buf, e, 8)
        o = _string_end(self._buf, e, o)
        self._pose = _HEADER + ((o + 7) & ~7)          # position x, y, z, orientation x, y, z, w
        self._twist = self._pose + 8 * (7 + 36)          # twist.linear x, y, z, angular x, y, z

    def encode(self, stamp_ns: int, x: float, y: float, qz: float, qw: float,
               drive_velocity: float, yaw_rate: float) -> bytes:
        buf = self._buf
        struct.pack_into("<iI", buf, _HEADER, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        struct.pack_into("<7d", buf, self._pose, x, y, 0.0, 0.0, 0.0, qz, qw)
        struct.pack_into("<d", buf, self._twist, drive_velocity)
        struct.pack_into("<d", buf, self._twist + 40, yaw_rate)
        return bytes(buf)


class JointStateEncoder:
    """Serialized ``sensor_msgs/JointState`` with fixed names and array lengths."""

    def __init__(self, names: list[str], positions: int, velocities: int):
        msg = JointState(name=list(names), position=[0.0] * positions, velocity=[0.0] * velocities)
        self._buf = bytearray(serialize_message(msg))
        self._np, self._nv = positions, velocities
        fields = decode_joint_state(bytes(self._buf))
        if fields is None or fields.name != list(names):
            raise RuntimeError("JointState template does not decode")
        # Offsets of the position and velocity doubles, found by walking the layout once.
        e = "<"
        o = _string_end(self._buf, e, 8)
        o = (o + 3) & ~3
        o += 4
        for _ in names:
            o = _string_end(self._buf, e, o)
        self._position, o = self._array_offset(o, positions)
        self._velocity, o = self._array_offset(o, velocities)
        self._pfmt, self._vfmt = f"<{positions}d", f"<{velocities}d"

    @staticmethod
    def _array_offset(o: int, n: int) -> tuple[int, int]:
        o = ((o + 3) & ~3) + 4
        if n:
            o = (o + 7) & ~7
        return _HEADER + o, o + 8 * n

    def encode(self, stamp_ns: int, positions=(), velocities=()) -> bytes:
        buf = self._buf
        struct.pack_into("<iI", buf, _HEADER, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        if self._np:
            struct.pack_into(self._pfmt, buf, self._position, *positions)
        if self._nv:
            struct.pack_into(self._vfmt, buf, self._velocity, *velocities)
        return bytes(buf)


class ClockEncoder:
    """Serialized ``rosgraph_msgs/Clock``."""

    def __init__(self):
        self._buf = bytearray(serialize_message(Clock()))

    def encode(self, stamp_ns: int) -> bytes:
        struct.pack_into("<iI", self._buf, _HEADER, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        return bytes(self._buf)


# -- messages and fields: builders for tests and tools, parsers for both ----------------------

def ns_to_time(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def time_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def make_odom(stamp_ns: int, m: Measurement, frame_id: str = ODOM_FRAME, child_frame_id: str = BASE_FRAME,
              msg: Odometry | None = None) -> Odometry:
    """The odometry message of ``m``; pass ``msg`` to refill a message instead of allocating one."""
    if msg is None:
        msg = Odometry()
        msg.header.frame_id = frame_id
        msg.child_frame_id = child_frame_id
    msg.header.stamp.sec = int(stamp_ns // 1_000_000_000)
    msg.header.stamp.nanosec = int(stamp_ns % 1_000_000_000)
    p = msg.pose.pose
    p.position.x, p.position.y = float(m.x), float(m.y)
    qx, qy, qz, qw = yaw_to_quaternion(m.theta)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = qx, qy, qz, qw
    msg.twist.twist.linear.x = float(m.drive_velocity)
    msg.twist.twist.angular.z = float(m.yaw_rate)
    return msg


def make_joint_states(stamp_ns: int, m: Measurement, drive_velocity_to_wheel_rate: float,
                      msg: JointState | None = None) -> JointState:
    """The joint states of ``m``; pass ``msg`` to refill a message instead of allocating one."""
    if msg is None:
        msg = JointState()
        msg.name = [STEERING, REAR_WHEEL]
    msg.header.stamp.sec = int(stamp_ns // 1_000_000_000)
    msg.header.stamp.nanosec = int(stamp_ns % 1_000_000_000)
    msg.position = [float(m.phi), float(m.rear_wheel_angle)]
    msg.velocity = [float(m.steering_rate), float(m.drive_velocity * drive_velocity_to_wheel_rate)]
    return msg


def make_drive_cmd(stamp_ns: int, drive_velocity: float, steering_rate: float,
                   steering_angle: float | None = None) -> JointState:
    msg = JointState()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.name = [DRIVE, STEERING]
    msg.velocity = [float(drive_velocity), float(steering_rate)]
    if steering_angle is not None:
        msg.position = [0.0, float(steering_angle)]
    return msg


def _index(names: Sequence[str], name: str) -> int | None:
    try:
        return list(names).index(name)
    except ValueError:
        return None


def parse_drive_cmd(msg: JointState) -> tuple[DriveCommand | None, str]:
    """``(command, "")`` or ``(None, reason)`` for a malformed or non-finite message."""
    return parse_drive_fields(list(msg.name), list(msg.velocity), list(msg.position))


def parse_drive_fields(names: Sequence[str], velocity: Sequence[float], position: Sequence[float]
                       ) -> tuple[DriveCommand | None, str]:
    """:func:`parse_drive_cmd` on the fields of the message (as the CDR decoders read them)."""
    i_drive, i_steer = _index(names, DRIVE), _index(names, STEERING)
    if i_drive is None or i_steer is None:
        return None, f"names must include {DRIVE!r} and {STEERING!r}, got {list(names)}"
    if len(velocity) != len(names):
        return None, f"velocity has {len(velocity)} entries for {len(names)} names"
    if position and len(position) != len(names):
        return None, f"position has {len(position)} entries for {len(names)} names"
    v1, v2 = float(velocity[i_drive]), float(velocity[i_steer])
    angle = float(position[i_steer]) if position else None
    values = [v1, v2] if angle is None else [v1, angle]
    if not all(math.isfinite(v) for v in values):
        return None, NON_FINITE
    if angle is not None:
        return DriveCommand(v1, 0.0, angle), ""
    return DriveCommand(v1, v2), ""


def state_from_fields(x: float, y: float, qx: float, qy: float, qz: float, qw: float,
                      joint_names: Sequence[str], joint_positions: Sequence[float]) -> tuple[State | None, str]:
    """The measured state ``(x, y, theta, phi)`` from the fields of a matching odom/joint_states pair
    (as the CDR decoders read them)."""
    if not all(math.isfinite(v) for v in (x, y, qx, qy, qz, qw)):
        return None, "non-finite odometry"
    if qx == qy == qz == qw == 0.0:
        return None, "zero quaternion"
    i = _index(joint_names, STEERING)
    if i is None or i >= len(joint_positions):
        return None, f"joint_states has no {STEERING!r} position"
    phi = float(joint_positions[i])
    if not math.isfinite(phi):
        return None, "non-finite steering angle"
    return (float(x), float(y), quaternion_to_yaw(qx, qy, qz, qw), phi), ""


# -- the two interfaces of the hot path ---------------------------------------------------------

class WorldWire:
    """The simulator's side of the wire: a measurement out (odom, joint_states, /clock, each
    published as soon as it is encoded), a drive command in."""

    def __init__(self, odom_frame: str = ODOM_FRAME, base_frame: str = BASE_FRAME,
                 wheel_rate_per_speed: float = 1.0, trailers: int = 0):
        self._odom = OdomEncoder(odom_frame, base_frame)
        self.trailers = int(trailers)  #: N: hitch_1..hitch_N follow steering and rear_wheel
        self._joints = JointStateEncoder([STEERING, REAR_WHEEL, *hitch_joint_names(trailers)], 2 + trailers,
                                         2 + trailers)
        self._clock = ClockEncoder()
        self.wheel_rate_per_speed = wheel_rate_per_speed  #: rad/s of the rear wheel per m/s of v1

    def encode_odom(self, stamp_ns: int, m: Measurement) -> bytes:
        _, _, qz, qw = yaw_to_quaternion(m.theta)
        return self._odom.encode(stamp_ns, m.x, m.y, qz, qw, m.drive_velocity, m.yaw_rate)

    def encode_joint_states(self, stamp_ns: int, m: Measurement) -> bytes:
        if self.trailers:
            return self._joints.encode(stamp_ns, (m.phi, m.rear_wheel_angle, *m.hitches),
                                       (m.steering_rate, m.drive_velocity * self.wheel_rate_per_speed, *m.hitch_rates))
        return self._joints.encode(stamp_ns, (m.phi, m.rear_wheel_angle),
                                   (m.steering_rate, m.drive_velocity * self.wheel_rate_per_speed))

    def encode_clock(self, stamp_ns: int) -> bytes:
        return self._clock.encode(stamp_ns)

    @staticmethod
    def decode_drive_cmd(data: bytes) -> tuple[DriveCommand | None, int, str]:
        """``(command, stamp_ns, "")``, or ``(None, 0, reason)`` with reason ``"malformed"``
        (not a JointState, names or lengths wrong) or ``"non_finite"``."""
        fields = decode_joint_state(data)
        if fields is None:
            return None, 0, "malformed"
        command, reason = parse_drive_fields(fields.name, fields.velocity, fields.position)
        if command is None:
            return None, 0, "non_finite" if reason == NON_FINITE else "malformed"
        return command, fields.stamp_ns, ""


class ControlWire:
    """The controller's side of the wire: odom and joint_states in, paired by stamp into the
    state (x, y, theta, phi), for a car towing ``trailers`` trailers
    ``(x, y, theta, phi, theta_1..theta_N)`` with ``theta_i`` from the hitch angles
    (:func:`car_common.trailer_geometry.trailer_headings_from_hitches`); a drive command ``(v1, v2)`` out."""

    decode_odom = staticmethod(decode_odom)
    decode_joint_states = staticmethod(decode_joint_state)

    def __init__(self, trailers: int = 0):
        self._cmd = JointStateEncoder([DRIVE, STEERING], 0, 2)
        self.trailers = int(trailers)

    def state(self, odom: OdomPose, joints: JointStateFields) -> tuple[State | None, str]:
        """The state of an odom/joint_states pair, or ``(None, reason)``."""
        state, reason = state_from_fields(odom.x, odom.y, odom.qx, odom.qy, odom.qz, odom.qw, joints.name,
                                          joints.position)
        if state is None or not self.trailers:
            return state, reason
        from car_common.trailer_geometry import trailer_headings_from_hitches

        hitches, reason = hitch_positions(joints.name, joints.position, self.trailers)
        if hitches is None:
            return None, reason
        return (*state, *trailer_headings_from_hitches(state[2], hitches)), ""  # type: ignore[return-value]

    def hitch_problem(self, joints: JointStateFields) -> tuple[str, str]:
        """``("", "")`` if ``joints`` carries exactly the hitch angles the configured trailers need
        (always, without trailers), else the drop key and message (:func:`hitch_problem`)."""
        return ("", "") if not self.trailers else hitch_problem(joints.name, joints.position, self.trailers)[1:]

    def encode_command(self, stamp_ns: int, drive_velocity: float, steering_rate: float) -> bytes:
        return self._cmd.encode(stamp_ns, (), (drive_velocity, steering_rate))
