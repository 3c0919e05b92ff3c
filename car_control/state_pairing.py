"""Pairing the two halves of a measured state by header stamp (pure).

The simulator publishes each state as two messages with the same stamp (exact integer
nanoseconds): ``odom`` (pose) and ``joint_states`` (steering angle), design.md "Interfaces". They
may arrive in either order, and one topic may be drained before the other after a backlog. A half
waits in its topic's :class:`HalfBuffer` until the other half with the same stamp arrives; the
rule is written once (:meth:`StatePairing._meet`) and used for both topics.
"""
from __future__ import annotations

from collections import Counter
from typing import Any, Generic, TypeVar

Odom = TypeVar("Odom")
Joints = TypeVar("Joints")


class HalfBuffer:
    """The unmatched halves of one topic by stamp (ns), oldest first, at most ``capacity``.

    An arrival beyond the capacity drops the oldest half, counted in ``dropped["unpaired_<topic>"]``.
    """

    def __init__(self, topic: str, capacity: int, dropped: Counter[str]) -> None:
        if capacity < 1:
            raise ValueError(f"pairing capacity must be >= 1, got {capacity}")
        self.topic = topic
        self.capacity = capacity
        self.waiting: dict[int, Any] = {}
        self._dropped = dropped
        self._overflow_key = f"unpaired_{topic}"

    def __len__(self) -> int:
        return len(self.waiting)

    def keep(self, stamp_ns: int, half: Any) -> None:
        """Wait for the other half; beyond the capacity the oldest waiting half is dropped."""
        waiting = self.waiting
        waiting[stamp_ns] = half
        if len(waiting) > self.capacity:
            del waiting[next(iter(waiting))]
            self._dropped[self._overflow_key] += 1

    def forget_before(self, stamp_ns: int) -> None:
        """Drop (uncounted: superseded, not lost) every half older than ``stamp_ns``."""
        waiting = self.waiting
        while waiting and next(iter(waiting)) < stamp_ns:
            del waiting[next(iter(waiting))]


class StatePairing(Generic[Odom, Joints]):
    """Pairs ``odom`` with ``joint_states`` of the same stamp; the pair is ``(odom, joint_states)``.

    ``capacity`` halves wait per topic (``dropped`` counts the overflow, see :class:`HalfBuffer`).
    """

    def __init__(self, capacity: int, dropped: Counter[str] | None = None) -> None:
        self.dropped: Counter[str] = Counter() if dropped is None else dropped
        self.odom = HalfBuffer("odom", capacity, self.dropped)
        self.joint_states = HalfBuffer("joint_states", capacity, self.dropped)

    def add_odom(self, stamp_ns: int, odom: Odom) -> tuple[Odom, Joints] | None:
        """An ``odom`` half: the completed pair, or None while its ``joint_states`` is missing."""
        joints = self._meet(self.odom, self.joint_states, stamp_ns, odom)
        return None if joints is None else (odom, joints)

    def add_joint_states(self, stamp_ns: int, joints: Joints) -> tuple[Odom, Joints] | None:
        """A ``joint_states`` half: the completed pair, or None while its ``odom`` is missing."""
        odom = self._meet(self.joint_states, self.odom, stamp_ns, joints)
        return None if odom is None else (odom, joints)

    @staticmethod
    def _meet(mine: HalfBuffer, other: HalfBuffer, stamp_ns: int, half: Any) -> Any | None:
        """The other half at ``stamp_ns`` if it waits (taken), else ``half`` waits in ``mine``."""
        found = other.waiting.pop(stamp_ns, None)
        if found is None:
            mine.keep(stamp_ns, half)
        return found

    def forget_before(self, stamp_ns: int) -> None:
        """A state at ``stamp_ns`` is paired: halves of older states can never be useful."""
        self.odom.forget_before(stamp_ns)
        self.joint_states.forget_before(stamp_ns)
