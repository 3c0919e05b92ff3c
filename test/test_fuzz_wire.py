"""Fuzzing the hot-path CDR decoders and encoders of car_common.ros.codecs with hypothesis.

Random bytes, truncated and bit-flipped valid messages: every decoder returns None or a decode of
the right shape, and never raises. Valid messages (any stamp, frame ids, joint names in any
script, any double including NaN and infinities) decode to exactly what rclpy's own
deserialization reads; encoders write what rclpy reads back as the message they were given."""
from __future__ import annotations

import math
import struct

import pytest

pytest.importorskip("rclpy")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from car_common.ros.codecs import (  # noqa: E402
    ClockEncoder,
    JointStateEncoder,
    JointStateFields,
    OdomEncoder,
    OdomPose,
    decode_joint_state,
    decode_odom,
)

DECODERS = (decode_odom, decode_joint_state)
SHAPES = {decode_odom: OdomPose, decode_joint_state: JointStateFields}

doubles = st.floats(allow_nan=True, allow_infinity=True, width=64)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
# ROS strings are NUL-terminated: a NUL inside one is not a valid string
names = st.text(st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)), max_size=12)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))
#: the stamps a builtin_interfaces/Time holds (sec is an int32), from 0
stamp_ns_values = st.integers(0, (2**31 - 1) * 1_000_000_000 + 999_999_999)


def bits(x: float) -> bytes:
    """Compare doubles by their bits (NaN equals itself, -0.0 differs from 0.0)."""
    return struct.pack("<d", x)


def same_doubles(a, b) -> bool:
    return [bits(x) for x in a] == [bits(y) for y in b]


def check_shape(decoder, result) -> None:
    """None, or a decode whose every field has its type."""
    if result is None:
        return
    assert isinstance(result, SHAPES[decoder])
    assert isinstance(result.stamp_ns, int)
    if isinstance(result, OdomPose):
        assert all(isinstance(v, float) for v in result[1:])
    else:
        assert all(isinstance(n, str) for n in result.name)
        assert all(isinstance(v, float) for v in result.position + result.velocity)


@st.composite
def odometries(draw) -> Odometry:
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = draw(stamps)
    m.header.frame_id, m.child_frame_id = draw(names), draw(names)
    p = m.pose.pose
    p.position.x, p.position.y, p.position.z = draw(doubles), draw(doubles), draw(doubles)
    q = p.orientation
    q.x, q.y, q.z, q.w = draw(doubles), draw(doubles), draw(doubles), draw(doubles)
    m.pose.covariance[draw(st.integers(0, 35))] = draw(doubles)
    m.twist.twist.linear.x, m.twist.twist.angular.z = draw(doubles), draw(doubles)
    return m


@st.composite
def joint_states(draw) -> JointState:
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = draw(stamps)
    m.header.frame_id = draw(names)
    m.name = draw(st.lists(names, max_size=5))
    m.position = draw(st.lists(doubles, max_size=6))
    m.velocity = draw(st.lists(doubles, max_size=6))
    m.effort = draw(st.lists(doubles, max_size=3))
    return m


def serialized(draw_strategy):
    return draw_strategy.map(serialize_message)


valid_messages = st.one_of(serialized(odometries()), serialized(joint_states()))


@settings(max_examples=400, deadline=None)
@given(data=st.binary(max_size=600))
def test_random_bytes_never_raise(data):
    for decoder in DECODERS:
        check_shape(decoder, decoder(data))


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=300))
def test_random_payload_after_a_valid_header_never_raises(data):
    for header in (b"\x00\x01\x00\x00", b"\x00\x00\x00\x00"):  # little and big endian CDR
        for decoder in DECODERS:
            check_shape(decoder, decoder(header + data))


@settings(max_examples=300, deadline=None)
@given(raw=valid_messages, cut=st.floats(0.0, 1.0))
def test_truncated_valid_messages_never_raise(raw, cut):
    data = raw[:int(cut * len(raw))]
    for decoder in DECODERS:
        check_shape(decoder, decoder(data))


@settings(max_examples=400, deadline=None)
@given(raw=valid_messages, flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(1, 255)),
                                          min_size=1, max_size=6))
def test_bit_flipped_valid_messages_never_raise(raw, flips):
    data = bytearray(raw)
    for where, mask in flips:
        data[min(len(data) - 1, int(where * len(data)))] ^= mask
    for decoder in DECODERS:
        check_shape(decoder, decoder(bytes(data)))


@settings(max_examples=300, deadline=None)
@given(msg=odometries())
def test_odometry_round_trips_against_rclpy(msg):
    raw = serialize_message(msg)
    back = deserialize_message(raw, Odometry)
    d = decode_odom(raw)
    p, q = back.pose.pose.position, back.pose.pose.orientation
    assert d.stamp_ns == back.header.stamp.sec * 1_000_000_000 + back.header.stamp.nanosec
    assert same_doubles(d[1:], (p.x, p.y, q.x, q.y, q.z, q.w))


@settings(max_examples=300, deadline=None)
@given(msg=joint_states())
def test_joint_state_round_trips_against_rclpy(msg):
    raw = serialize_message(msg)
    back = deserialize_message(raw, JointState)
    d = decode_joint_state(raw)
    assert d is not None
    assert d.stamp_ns == back.header.stamp.sec * 1_000_000_000 + back.header.stamp.nanosec
    assert d.name == list(back.name)
    assert same_doubles(d.position, back.position) and same_doubles(d.velocity, back.velocity)


@settings(max_examples=200, deadline=None)
@given(frame=names, child=names, stamp_ns=stamp_ns_values, values=st.lists(doubles, min_size=6, max_size=6))
def test_odom_encoder_writes_what_rclpy_reads(frame, child, stamp_ns, values):
    x, y, qz, qw, v1, yaw_rate = values
    raw = OdomEncoder(frame, child).encode(stamp_ns, x, y, qz, qw, v1, yaw_rate)
    m = deserialize_message(raw, Odometry)
    assert (m.header.frame_id, m.child_frame_id) == (frame, child)
    assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == stamp_ns
    p, q = m.pose.pose.position, m.pose.pose.orientation
    assert same_doubles((p.x, p.y, q.z, q.w, m.twist.twist.linear.x, m.twist.twist.angular.z), values)
    assert same_doubles(decode_odom(raw)[1:], (x, y, 0.0, 0.0, qz, qw))


@settings(max_examples=200, deadline=None)
@given(joint_names=st.lists(names.filter(bool), max_size=4), n_pos=st.integers(0, 4), n_vel=st.integers(0, 4),
       stamp_ns=stamp_ns_values, data=st.data())
def test_joint_state_encoder_writes_what_rclpy_reads(joint_names, n_pos, n_vel, stamp_ns, data):
    positions = data.draw(st.lists(doubles, min_size=n_pos, max_size=n_pos))
    velocities = data.draw(st.lists(doubles, min_size=n_vel, max_size=n_vel))
    raw = JointStateEncoder(joint_names, n_pos, n_vel).encode(stamp_ns, positions, velocities)
    m = deserialize_message(raw, JointState)
    assert list(m.name) == joint_names
    assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == stamp_ns
    assert same_doubles(m.position, positions) and same_doubles(m.velocity, velocities)
    d = decode_joint_state(raw)
    assert d.name == joint_names and same_doubles(d.position, positions)


@settings(max_examples=100, deadline=None)
@given(stamp_ns=stamp_ns_values)
def test_clock_encoder_writes_what_rclpy_reads(stamp_ns):
    m = deserialize_message(ClockEncoder().encode(stamp_ns), Clock)
    assert m.clock.sec * 1_000_000_000 + m.clock.nanosec == stamp_ns


def test_non_finite_decodes_are_left_for_the_input_guard():
    m = Odometry()
    m.pose.pose.position.x = math.inf
    assert decode_odom(serialize_message(m)).x == math.inf
