"""The odom/joint_states pairing by stamp, in process (no ROS): car_control.state_pairing."""
from __future__ import annotations

from collections import Counter

import pytest

from car_control.state_pairing import HalfBuffer, StatePairing


def test_halves_pair_by_stamp_in_either_order_and_the_pair_is_odom_first():
    pairing = StatePairing(4)
    assert pairing.add_odom(10, "odom10") is None
    assert pairing.add_joint_states(10, "js10") == ("odom10", "js10")
    assert pairing.add_joint_states(11, "js11") is None
    assert pairing.add_odom(11, "odom11") == ("odom11", "js11")
    assert len(pairing.odom) == len(pairing.joint_states) == 0


def test_interleaved_and_out_of_order_stamps_pair_exactly():
    pairing = StatePairing(4)
    assert pairing.add_odom(1, "o1") is None
    assert pairing.add_odom(2, "o2") is None
    assert pairing.add_joint_states(3, "j3") is None
    assert pairing.add_joint_states(2, "j2") == ("o2", "j2")   # a later stamp first: no mix-up
    assert pairing.add_odom(3, "o3") == ("o3", "j3")
    assert pairing.add_joint_states(1, "j1") == ("o1", "j1")
    assert pairing.add_joint_states(4, "j4") is None           # never pairs with another stamp
    assert pairing.dropped == Counter()


def test_beyond_the_capacity_the_oldest_half_is_dropped_and_counted_per_topic():
    dropped: Counter[str] = Counter()
    pairing = StatePairing(2, dropped)
    for stamp in (1, 2, 3):
        pairing.add_odom(stamp, f"o{stamp}")
    assert dropped == {"unpaired_odom": 1} and list(pairing.odom.waiting) == [2, 3]
    assert pairing.add_joint_states(1, "j1") is None            # its odom was the one dropped
    assert pairing.add_joint_states(3, "j3") == ("o3", "j3")
    for stamp in (5, 6):
        pairing.add_joint_states(stamp, f"j{stamp}")
    assert dropped == {"unpaired_odom": 1, "unpaired_joint_states": 1}
    assert list(pairing.joint_states.waiting) == [5, 6]


def test_forget_before_drops_older_halves_of_both_topics_uncounted():
    pairing = StatePairing(8)
    for stamp in (1, 2, 5):
        pairing.add_odom(stamp, f"o{stamp}")
    for stamp in (3, 6):
        pairing.add_joint_states(stamp, f"j{stamp}")
    pairing.forget_before(5)
    assert list(pairing.odom.waiting) == [5] and list(pairing.joint_states.waiting) == [6]
    assert pairing.dropped == Counter()
    assert pairing.add_joint_states(5, "j5") == ("o5", "j5")
    assert pairing.add_odom(6, "o6") == ("o6", "j6")


def test_a_repeated_half_replaces_the_waiting_one():
    pairing = StatePairing(2)
    pairing.add_odom(7, "first")
    pairing.add_odom(7, "again")
    assert pairing.add_joint_states(7, "j7") == ("again", "j7")
    assert pairing.dropped == Counter()


def test_the_capacity_must_be_positive():
    with pytest.raises(ValueError, match="capacity"):
        HalfBuffer("odom", 0, Counter())
