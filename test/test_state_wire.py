"""The hot-path CDR decoders agree with rclpy's own serialization, and refuse garbage."""
import math
import random
import struct

import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from car_common.ros.codecs import decode_joint_state, decode_odom


def random_odom(rng: random.Random) -> Odometry:
    m = Odometry()
    m.header.stamp.sec = rng.randint(0, 2**31 - 1)
    m.header.stamp.nanosec = rng.randint(0, 999_999_999)
    m.header.frame_id = "o" * rng.randint(0, 9)
    m.child_frame_id = "b" * rng.randint(0, 9)
    p = m.pose.pose
    p.position.x, p.position.y, p.position.z = (rng.uniform(-1e3, 1e3) for _ in range(3))
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (rng.uniform(-1, 1) for _ in range(4))
    m.twist.twist.linear.x = rng.uniform(-5, 5)
    return m


def test_odometry_fields_equal_what_was_serialized():
    rng = random.Random(1)
    for _ in range(300):
        m = random_odom(rng)
        d = decode_odom(serialize_message(m))
        p = m.pose.pose
        assert d == (m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, p.position.x, p.position.y,
                     p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)


def test_joint_state_fields_equal_what_was_serialized():
    rng = random.Random(2)
    for _ in range(300):
        m = JointState()
        m.header.stamp.sec = rng.randint(0, 1000)
        m.header.stamp.nanosec = rng.randint(0, 999_999_999)
        m.header.frame_id = "f" * rng.randint(0, 7)
        n = rng.randint(0, 4)
        m.name = ["j" * rng.randint(1, 8) for _ in range(n)]
        m.position = [rng.uniform(-3, 3) for _ in range(rng.choice([0, n, n + 1]))]
        m.velocity = [rng.uniform(-3, 3) for _ in range(rng.choice([0, n]))]
        m.effort = [1.0] * rng.randint(0, 2)
        d = decode_joint_state(serialize_message(m))
        assert d.stamp_ns == m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        assert d.name == list(m.name)
        assert d.position == list(m.position) and d.velocity == list(m.velocity)


def test_non_finite_values_pass_through_for_the_caller_to_refuse():
    m = Odometry()
    m.pose.pose.position.x = math.nan
    assert math.isnan(decode_odom(serialize_message(m)).x)


@pytest.mark.parametrize("data", [b"", b"\x00\x01\x00\x00", b"\x07\x07" + bytes(40), b"\x00\x01\x00\x00" + bytes(12)])
def test_garbage_is_refused(data):
    assert decode_odom(data) is None
    assert decode_joint_state(data) is None


def test_truncated_messages_are_refused():
    m = JointState(name=["drive", "steering"], velocity=[1.0, 2.0])
    raw = serialize_message(m)
    # Every cut into the fields the decoder reads (up to the last velocity) is refused.
    end = raw.rfind(struct.pack("<d", 2.0)) + 8
    for cut in range(0, end):
        assert decode_joint_state(raw[:cut]) is None, cut
    raw = serialize_message(random_odom(random.Random(3)))
    assert decode_odom(raw[:40]) is None


def test_encoders_write_what_rclpy_reads_back_as_the_same_message():
    # Compared after rclpy's own deserialization: CDR padding bytes are unspecified (rclpy
    # leaves them uninitialised), so byte equality is not the contract.
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock

    from car_common.frames import yaw_to_quaternion
    from car_common.ros.codecs import (
        ClockEncoder,
        JointStateEncoder,
        OdomEncoder,
        make_drive_cmd,
        make_joint_states,
        make_odom,
    )
    from car_common.types import Measurement

    rng = random.Random(4)
    odom_enc = OdomEncoder("odom", "base_link")
    js_enc = JointStateEncoder(["steering", "rear_wheel"], 2, 2)
    cmd_enc = JointStateEncoder(["drive", "steering"], 0, 2)
    clock_enc = ClockEncoder()
    for _ in range(200):
        stamp = rng.randint(0, 10**12)
        m = Measurement(*(rng.uniform(-10, 10) for _ in range(8)))
        _, _, qz, qw = yaw_to_quaternion(m.theta)
        assert deserialize_message(odom_enc.encode(stamp, m.x, m.y, qz, qw, m.drive_velocity, m.yaw_rate),
                                   Odometry) == make_odom(stamp, m)
        assert deserialize_message(js_enc.encode(stamp, (m.phi, m.rear_wheel_angle),
                                                 (m.steering_rate, m.drive_velocity / 0.3)),
                                   JointState) == make_joint_states(stamp, m, 1 / 0.3)
        v1, v2 = rng.uniform(-5, 5), rng.uniform(-5, 5)
        assert deserialize_message(cmd_enc.encode(stamp, (), (v1, v2)), JointState) == make_drive_cmd(stamp, v1, v2)
        c = Clock()
        c.clock.sec, c.clock.nanosec = stamp // 10**9, stamp % 10**9
        assert deserialize_message(clock_enc.encode(stamp), Clock) == c


def test_the_two_interfaces_speak_the_contract_to_each_other():
    """WorldWire (simulator) and ControlWire (controller): a measurement encoded by one side is
    the messages make_odom/make_joint_states build and the state the other side decodes; a
    command encoded by the controller is what the simulator decodes, stamp included."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock

    from car_common.frames import quaternion_to_yaw
    from car_common.ros.codecs import ControlWire, WorldWire, make_drive_cmd, make_joint_states, make_odom
    from car_common.types import DriveCommand, Measurement

    rng = random.Random(5)
    world, control = WorldWire("odom", "base_link", 1 / 0.3), ControlWire()
    for _ in range(200):
        stamp = rng.randint(0, 10**12)
        m = Measurement(*(rng.uniform(-3, 3) for _ in range(8)))
        odom, joints = world.encode_odom(stamp, m), world.encode_joint_states(stamp, m)
        assert deserialize_message(odom, Odometry) == make_odom(stamp, m)
        assert deserialize_message(joints, JointState) == make_joint_states(stamp, m, 1 / 0.3)
        assert deserialize_message(world.encode_clock(stamp), Clock).clock.nanosec == stamp % 10**9
        o, j = control.decode_odom(odom), control.decode_joint_states(joints)
        assert o.stamp_ns == j.stamp_ns == stamp
        state, reason = control.state(o, j)
        assert reason == "" and state == (m.x, m.y, quaternion_to_yaw(o.qx, o.qy, o.qz, o.qw), m.phi)
        v1, v2 = rng.uniform(-5, 5), rng.uniform(-5, 5)
        assert world.decode_drive_cmd(control.encode_command(stamp, v1, v2)) == (DriveCommand(v1, v2), stamp, "")
        assert world.decode_drive_cmd(serialize_message(make_drive_cmd(stamp, v1, 0.0, 0.25))) == (
            DriveCommand(v1, 0.0, 0.25), stamp, "")
    assert world.decode_drive_cmd(b"\x00\x01") == (None, 0, "malformed")
    assert world.decode_drive_cmd(control.encode_command(1, math.nan, 0.0)) == (None, 0, "non_finite")
    bad = serialize_message(JointState(name=["drive"], velocity=[1.0]))
    assert world.decode_drive_cmd(bad) == (None, 0, "malformed")
    js = control.decode_joint_states(serialize_message(JointState(name=["rear_wheel"], position=[1.0])))
    assert control.state(control.decode_odom(odom), js)[0] is None
