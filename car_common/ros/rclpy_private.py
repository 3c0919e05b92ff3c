"""Every use of rclpy's private API in the project, in one place, behind a version check.

The hot path waits on a few subscriptions with a wait set of its own instead of the executor's
(see :mod:`car_common.ros.loops`): that needs rclpy's C extension (``_rclpy.WaitSet``, a
subscription handle's ``take_message``), the subscription's callback kind (``_callback_type``),
and, for the recorder, the time source's ``/clock`` subscription (``node._time_source``). None of
these is public, so they are used only here, and only with an rclpy whose major version was
checked to have them (:data:`KNOWN_MAJORS`). With any other rclpy, :func:`private_api_problem`
says why and :func:`car_common.ros.loops.make_poller` falls back to the public executor.

Every wait set made here also holds a signal guard condition (as rclpy's own
``wait_for_message.py`` does): rclpy's SIGINT handler triggers it, so Ctrl-C wakes a blocked
wait at once instead of after its timeout.
"""
from __future__ import annotations

from importlib import metadata
from typing import Sequence

#: rclpy majors whose private API above was checked: 7 = Jazzy (the one this project runs on).
KNOWN_MAJORS = {7: "jazzy"}


def rclpy_version() -> str:
    """The installed rclpy's version, e.g. ``"7.1.5"`` (``""`` when it cannot be told)."""
    try:
        return metadata.version("rclpy")
    except metadata.PackageNotFoundError:
        return ""


def private_api_problem(version: str | None = None) -> str:
    """``""`` when rclpy ``version`` (default: the installed one) has the private API used here,
    else a one-line reason naming the version and the known majors."""
    version = rclpy_version() if version is None else version
    major = version.split(".", 1)[0]
    known = ", ".join(f"{m} ({name})" for m, name in sorted(KNOWN_MAJORS.items()))
    if not major.isdigit() or int(major) not in KNOWN_MAJORS:
        return (f"rclpy {version or '(unknown version)'} is not a known major version (known: {known}); "
                f"its private wait-set API is not used")
    try:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.subscription import Subscription
    except ImportError as exc:
        return f"rclpy {version}: {exc}"
    if not hasattr(_rclpy, "WaitSet") or not hasattr(Subscription, "CallbackType"):
        return f"rclpy {version} has no _rclpy.WaitSet or Subscription.CallbackType"
    return ""


def require_private_api() -> None:
    """Raise RuntimeError with :func:`private_api_problem`'s reason when there is one."""
    problem = private_api_problem()
    if problem:
        raise RuntimeError(problem)


class SubscriptionWaitSet:
    """A wait set holding ``subscriptions`` and a signal guard condition, and the takes that
    go with it. Made only after :func:`require_private_api`."""

    def __init__(self, context, subscriptions: Sequence):
        require_private_api()
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.signals import SignalHandlerGuardCondition
        from rclpy.subscription import Subscription

        self.subscriptions = list(subscriptions)
        self._wait_set = _rclpy.WaitSet(len(self.subscriptions), 1, 0, 0, 0, 0, context.handle)
        self._signal = SignalHandlerGuardCondition(context=context)
        self._with_info = Subscription.CallbackType.WithMessageInfo
        #: set when a wait ended because rclpy's signal handler triggered the guard condition
        self.signalled = False

    def wait_and_take(self, timeout_sec: float) -> int:
        """Block up to ``timeout_sec`` (< 0: until something is ready or a signal comes), then
        take and dispatch what is queued on the ready subscriptions, in the given order (callers
        put what must go first, first); how many messages were handled."""
        ws = self._wait_set
        ws.clear_entities()
        for s in self.subscriptions:
            ws.add_subscription(s.handle)
        ws.add_guard_condition(self._signal.handle)
        ws.wait(-1 if timeout_sec < 0 else int(timeout_sec * 1e9))
        ready = set(ws.get_ready_entities("subscription"))
        if not ready:
            if self._signal.handle.pointer in ws.get_ready_entities("guard_condition"):
                self.signalled = True
            return 0
        return sum(self.drain(sub) for sub in self.subscriptions if sub.handle.pointer in ready)

    def take_pending(self) -> int:
        """Handle every message already queued, without waiting; how many were handled."""
        return sum(self.drain(sub) for sub in self.subscriptions)

    def drain(self, sub) -> int:
        """Take and dispatch the messages queued on ``sub`` until it is empty; how many."""
        with_info = sub._callback_type is self._with_info
        handled = 0
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return handled
            if with_info:
                sub.callback(taken[0], taken[1])
            else:
                sub.callback(taken[0])
            handled += 1

    def destroy(self) -> None:
        """Unregister the signal guard condition (the wait set goes with the object); safe to
        call twice and after the context has been shut down."""
        try:
            self._signal.destroy()
        except Exception:  # noqa: BLE001 - InvalidHandle or ValueError: already destroyed
            pass


def take_raw(sub, msg_class) -> tuple | None:
    """One queued message of a raw subscription with its info, ``(bytes, info)``, or None."""
    with sub.handle:
        return sub.handle.take_message(msg_class, True)


def clock_subscription(node) -> object | None:
    """The subscription through which the node's clock follows ``/clock`` (``use_sim_time``), or None."""
    return getattr(getattr(node, "_time_source", None), "_clock_sub", None)



def parameter_overrides(node) -> dict:
    """The parameters given on the command line or in a params file (``-p``, ``--params-file``),
    by name, including those not declared (rclpy has no public accessor)."""
    return dict(getattr(node, "_parameter_overrides", {}))
