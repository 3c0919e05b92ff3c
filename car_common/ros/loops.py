"""The loops the nodes run, written once: lockstep, realtime (ticking or answering) and batched.

rclpy's executors rebuild a wait set holding every entity of the node (parameter services,
QoS event handlers, timers) on every wait; at a 1 kHz lockstep loop that costs more than the
messages themselves. :class:`SubscriptionPoller` waits on just the subscriptions of the hot
path, takes what is ready and calls their callbacks; the node's executor is still spun now and
then (``service_period``) for everything else (timers, parameter services, cold topics). The
wait set and the takes are rclpy's private API (:mod:`car_common.ros.rclpy_private`); on an
rclpy whose major version that API was not checked on, the poller says so once and lets the
executor do the waiting instead (same callbacks, slower). Ctrl-C wakes a blocked poll at once.

- :func:`spin_lockstep`: wait on the hot subscriptions (the answer to the state just published,
  or the state to answer), serve the executor now and then.
- :func:`spin_ticks`: the simulator's realtime loop, one tick per period of wall time.
- :func:`spin_answering`: the controller's realtime loop, answering states as they come.
- :func:`spin_batched`: the recorder's loop, many messages per wake-up.
"""
from __future__ import annotations

import inspect
import time
from typing import Callable, Protocol, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor

from car_common.ros.rclpy_private import SubscriptionWaitSet, clock_subscription, private_api_problem


class _ExecutorTakes:
    """The poller's fallback on an rclpy of unknown private API: the executor waits and takes;
    the subscriptions' callbacks are wrapped to count what was handled."""

    def __init__(self, executor, subscriptions: Sequence):
        self.executor = executor
        self.handled = 0
        self.signalled = False
        for sub in subscriptions:
            sub.callback = self._counting(sub.callback)

    def _counting(self, callback: Callable) -> Callable:
        """``callback`` counting its calls, of the same arity (rclpy tells a callback that takes
        the message info by its signature)."""
        try:
            inspect.signature(callback).bind(object())
        except TypeError:
            def counted_with_info(msg, info) -> None:
                self.handled += 1
                callback(msg, info)
            return counted_with_info

        def counted(msg) -> None:
            self.handled += 1
            callback(msg)
        return counted

    def wait_and_take(self, timeout_sec: float) -> int:
        before = self.handled
        self.executor.spin_once(timeout_sec=None if timeout_sec < 0 else timeout_sec)
        return self.handled - before

    def take_pending(self) -> int:
        before, seen = self.handled, -1
        while seen != self.handled:
            seen = self.handled
            self.executor.spin_once(timeout_sec=0)
        return self.handled - before

    def destroy(self) -> None:
        pass


class SubscriptionPoller:
    """Wait on ``subscriptions`` only; dispatch each message to the subscription's callback."""

    def __init__(self, node, subscriptions: Sequence, executor, service_period: float = 0.02):
        self.node = node
        self.subscriptions = list(subscriptions)
        self.executor = executor
        self.service_period = service_period
        self._last_service = 0.0
        problem = private_api_problem()
        if problem:
            node.get_logger().warning(f"{problem}: waiting through the executor instead (slower)")
            self._takes = _ExecutorTakes(executor, self.subscriptions)
            self.poll = self._poll_through_executor  # the executor serves everything as it waits
        else:
            self._takes = SubscriptionWaitSet(node.context, self.subscriptions)

    @property
    def signalled(self) -> bool:
        """Whether a wait was ended by a signal (Ctrl-C) rather than a message or the timeout."""
        return self._takes.signalled

    def poll(self, timeout_sec: float, service: bool = True) -> int:
        """Wait up to ``timeout_sec`` (< 0: no limit) for hot-path messages; how many were handled.

        Also spins the executor without blocking when ``service_period`` has passed (and
        ``service`` is true), so timers and services keep running.
        """
        if service:
            now = time.monotonic()
            if now - self._last_service >= self.service_period:
                self._last_service = now
                self.executor.spin_once(timeout_sec=0)
        return self._takes.wait_and_take(timeout_sec)

    def _poll_through_executor(self, timeout_sec: float, service: bool = True) -> int:
        return self._takes.wait_and_take(timeout_sec)

    def take_pending(self) -> int:
        """Handle every message already queued on the subscriptions, without waiting (no wait
        set: one take per subscription when nothing is there); returns how many were handled."""
        return self._takes.take_pending()

    def close(self) -> None:
        """Release the signal guard condition (the poller is not used after this)."""
        self._takes.destroy()


def spin_lockstep(executor, poller: SubscriptionPoller, running: Callable[[], bool],
                  started: Callable[[], bool] | None = None, timeout_s: float = 0.05,
                  idle_timeout_s: float = 0.1) -> None:
    """Lockstep: while ``running()``, wait on the poller's subscriptions (up to ``timeout_s``
    at a time; the executor is served every ``poller.service_period``). Until ``started()`` (when
    given) only the executor is spun, ``idle_timeout_s`` at a time (timers, discovery)."""
    poll = poller.poll
    if started is None:
        while running():
            poll(timeout_s)
        return
    while running():
        if started():
            poll(timeout_s)
        else:
            executor.spin_once(timeout_sec=idle_timeout_s)


class TickDeadlines(Protocol):
    """The tick clock :func:`spin_ticks` follows (:class:`car_sim.stepper.TickClock`)."""

    def remaining(self, now_s: float) -> float: ...


class WakeLateness(Protocol):
    """How late a blocking wait wakes (:class:`car_sim.stepper.WakeMargin`)."""

    value_s: float

    def observe(self, overshoot_s: float) -> None: ...


def spin_ticks(executor, inputs: SubscriptionPoller, clock: TickDeadlines, margin: WakeLateness,
               on_tick: Callable[[float], None], running: Callable[[], bool], service_period_s: float = 0.02,
               service_max_delay_s: float = 0.5) -> None:
    """Realtime ticking: ``on_tick(now)`` once each tick is due on ``clock`` (wall s).

    Before each tick every input already queued is taken, so a tick uses all that arrived before
    it. Between ticks the loop blocks on the inputs (handling each as it comes) until
    ``margin.value_s`` before the deadline and spins on the clock only for that margin (a
    blocking wait would wake too late); each wait that times out tells the margin how late it
    woke. Timers and services (the executor) run every ``service_period_s`` where the slack
    before the next tick holds their measured cost, and at the latest ``service_max_delay_s``
    after they were due. A tick period shorter than a tick takes is an overrun every tick: the
    loop then ticks as fast as it can, still taking inputs before each tick.
    """
    service_due = time.monotonic()
    service_cost = 0.0  # an upper estimate of one executor pass, s
    while running():
        now = time.monotonic()
        remaining = clock.remaining(now)
        if now >= service_due and (remaining > service_cost + margin.value_s
                                   or now >= service_due + service_max_delay_s):
            executor.spin_once(timeout_sec=0)
            cost = time.monotonic() - now
            service_cost = max(cost, 0.95 * service_cost + 0.05 * cost)
            service_due = now + service_period_s
        elif remaining <= 0:
            inputs.take_pending()
            on_tick(now)
        elif remaining > margin.value_s:
            timeout = min(remaining - margin.value_s, 0.1)
            if inputs.poll(timeout, service=False) == 0:  # timed out: learn how late it woke
                margin.observe(time.monotonic() - now - timeout)
        # else: spin on the clock for the margin


def spin_answering(executor, poller: SubscriptionPoller, answer: Callable[[], None],
                   on_service: Callable[[], None], running: Callable[[], bool], service_period_s: float,
                   service_passes: int = 2) -> None:
    """Realtime answering: take every state that has arrived, then ``answer()`` the newest.

    Every ``service_period_s`` the executor serves the rest (``service_passes`` callbacks: the
    ``/clock`` for the node clock and one other), the newest state is answered again (a clock
    or reference may have come with it) and ``on_service()`` runs (e.g. the stale-state check).
    """
    next_service = 0.0
    while running():
        poller.poll(service_period_s, service=False)
        answer()
        now = time.monotonic()
        if now >= next_service:
            next_service = now + service_period_s
            for _ in range(service_passes):
                executor.spin_once(timeout_sec=0)
            answer()
            on_service()


#: How long a stopping node waits for its subscribers to acknowledge what is still in flight, wall s.
ACK_TIMEOUT_S = 3.0


def wait_for_acks(publishers: Sequence, timeout_s: float = ACK_TIMEOUT_S) -> bool:
    """Block until every reliable subscriber of ``publishers`` has acknowledged all they were sent,
    at most ``timeout_s`` wall s for all of them; true if all were. DDS acknowledges at the writer's
    next heartbeat (0-3 s with Fast DDS's defaults), so a subscriber behind the publisher (the
    recorder) still gets the last messages before the publisher goes."""
    deadline = time.monotonic() + timeout_s
    return all([publisher.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic())))
                for publisher in publishers])


def spin_for(executor, running: Callable[[], bool], seconds: float, timeout_s: float = 0.05) -> None:
    """Spin the executor for ``seconds`` of wall time (or until not ``running()``)."""
    end = time.monotonic() + seconds
    while running() and time.monotonic() < end:
        executor.spin_once(timeout_sec=timeout_s)


def spin_batched(node, subscriptions: Callable[[], list], stop: Callable[[], bool], batch_period: float = 0.005,
                 drain_quiet: float = 0.3, drain_max: float = 2.0) -> None:
    """Spin ``node`` so that each wake-up takes many messages, until ``stop()``; then drain.

    Waking once per message costs the executor's wait-set round trip for every message (~0.3 ms
    in rclpy), which at 4000 msg/s takes a core from the loop being recorded. Instead the loop
    waits on ``subscriptions()`` only (a :class:`SubscriptionPoller`, made again when their
    number changes), takes everything queued, then sleeps ``batch_period``; the queues hold what
    arrives meanwhile. With ``use_sim_time`` the node clock follows ``/clock`` through the time
    source's own subscription: it is taken first in every batch, so log times are current.
    When asked to stop it keeps taking until nothing has arrived for ``drain_quiet`` seconds, so
    what was queued (or still in flight) when the signal came is handled too; and at most
    ``drain_max`` seconds, so publishers that go on publishing (a live system, another run on the
    domain) cannot keep it from ending.
    """
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    poller: SubscriptionPoller | None = None
    known = -1
    quiet_since: float | None = None
    stop_since: float | None = None
    try:
        while rclpy.ok():
            subs = list(subscriptions())
            clock_sub = clock_subscription(node)
            if clock_sub is not None:
                subs.insert(0, clock_sub)
            if len(subs) != known:
                known = len(subs)
                if poller is not None:
                    poller.close()
                poller = SubscriptionPoller(node, subs, executor, service_period=0.02) if subs else None
            stopping = stop()
            if poller is None:
                if stopping:
                    return
                executor.spin_once(timeout_sec=0.05)
                continue
            handled = poller.poll(0.02 if stopping else 0.05, service=not stopping)
            if stopping:
                now = time.monotonic()
                stop_since = now if stop_since is None else stop_since
                if now - stop_since >= drain_max:
                    return
                if handled:
                    quiet_since = None
                elif quiet_since is None:
                    quiet_since = now
                elif now - quiet_since >= drain_quiet:
                    return
            else:
                time.sleep(batch_period)
    finally:
        if poller is not None:
            poller.close()
