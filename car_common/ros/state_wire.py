"""Reading the hot-path fields straight from serialized messages (CDR), without building
Python message objects.

At 1 kHz, rclpy's deserialisation of a ``nav_msgs/Odometry`` into nested Python objects (two
36-element covariances, a dozen sub-messages) costs more than the control law itself. The
controller and the simulator therefore subscribe to ``odom``, ``joint_states`` and ``drive_cmd``
raw and read only what they use: the stamp, the pose, the joint names and their positions and
velocities. The layout is the plain CDR of ROS 2 (XCDR1, 4-byte encapsulation header, primitives
aligned to their size relative to the payload); :mod:`test.test_state_wire` checks every decoder
against ``rclpy.serialization.serialize_message``.

Decoders return ``None`` for a payload that is truncated or not CDR, so nodes drop and count it.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

_HEADER = 4  # encapsulation: 2 bytes representation id, 2 bytes options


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


# -- encoders: fixed-layout messages written into a template -----------------------------------

def _serialize(msg) -> bytes:
    from rclpy.serialization import serialize_message

    return serialize_message(msg)


class OdomEncoder:
    """Serialized ``nav_msgs/Odometry`` with fixed frame ids: stamp, planar pose, v1 and yaw rate
    written into a template made by rclpy (so every other byte is rclpy's own)."""

    def __init__(self, frame_id: str, child_frame_id: str):
        from nav_msgs.msg import Odometry

        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = frame_id, child_frame_id
        self._buf = bytearray(_serialize(msg))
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
        from sensor_msgs.msg import JointState

        msg = JointState(name=list(names), position=[0.0] * positions, velocity=[0.0] * velocities)
        self._buf = bytearray(_serialize(msg))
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
        from rosgraph_msgs.msg import Clock

        self._buf = bytearray(_serialize(Clock()))

    def encode(self, stamp_ns: int) -> bytes:
        struct.pack_into("<iI", self._buf, _HEADER, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        return bytes(self._buf)
