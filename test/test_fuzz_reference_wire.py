"""Fuzzing the reference decoders the controller runs on what arrives (issue 9, item 9): the raw
CDR reader of ``reference_trajectory`` and the ``reference_spec`` parser. Random, truncated and
bit-flipped input gives ``(None, reason)`` or a valid reference, never an exception."""
from __future__ import annotations

import json

import pytest

pytest.importorskip("rclpy")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st
from rclpy.serialization import serialize_message  # noqa: E402

from car_control.nodes import reference_wire as wire  # noqa: E402
from car_control.reference import spec as ref_spec  # noqa: E402
from car_control.reference.kinds import build_reference  # noqa: E402

REFERENCE = build_reference("trajectory", "eight", {"size": 1.0, "angular_frequency": 0.5}, 0.0, "forward",
                            wheelbase=1.0, sample_period=0.01, duration=1.0)
VALID_CDR = serialize_message(wire.trajectory_to_msg(REFERENCE.window(0, len(REFERENCE))))
VALID_SPEC = json.loads(ref_spec.trajectory_spec("eight", {"size": 1.0, "angular_frequency": 0.5}, 0.0, "forward", 1.0,
                                           0.01, 1.0, REFERENCE, REFERENCE.window(0, 10)))


def _result_is_sane(result) -> None:
    value, reason = result
    assert (value is None) == bool(reason)
    if value is not None:
        assert len(value) >= 1


def test_the_valid_message_and_spec_decode():
    table, reason = wire.msg_to_trajectory(VALID_CDR)
    assert reason == "" and len(table) == len(REFERENCE)
    lazy, reason = ref_spec.spec_to_trajectory(json.dumps(VALID_SPEC))
    assert reason == "" and lazy.sample(0.5) == REFERENCE.sample(0.5)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600))
def test_random_bytes_never_raise(data):
    _result_is_sane(wire.msg_to_trajectory(data))


@settings(max_examples=300, deadline=None)
@given(st.integers(0, len(VALID_CDR)), st.lists(st.tuples(st.integers(0, len(VALID_CDR) - 1), st.integers(0, 7)),
                                                max_size=4))
def test_cut_and_flipped_trajectories_never_raise(cut, flips):
    data = bytearray(VALID_CDR[:cut] if cut < len(VALID_CDR) else VALID_CDR)
    for index, bit in flips:
        if index < len(data):
            data[index] ^= 1 << bit
    _result_is_sane(wire.msg_to_trajectory(bytes(data)))


json_values = st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
                           lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner,
                                                                                      max_size=3), max_leaves=8)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(sorted(VALID_SPEC)), json_values, max_size=4))
def test_specs_with_changed_fields_never_raise(changes):
    spec = dict(VALID_SPEC, **changes)
    result = ref_spec.spec_to_trajectory(json.dumps(spec))
    _result_is_sane(result)
    value, _ = result
    if value is not None:          # what is accepted can be sampled, or its failure is caught by the node
        try:
            value.sample(value.start_time)
        except (ValueError, OverflowError, ZeroDivisionError, TypeError):
            pass


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_spec_text_never_raises(text):
    _result_is_sane(ref_spec.spec_to_trajectory(text))
