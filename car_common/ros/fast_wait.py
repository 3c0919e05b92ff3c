"""Waiting on a few subscriptions without the executor's per-wait overhead.

rclpy's executors rebuild a wait set holding every entity of the node (parameter services,
QoS event handlers, timers) on every wait; at a 1 kHz lockstep loop that costs more than the
messages themselves. :class:`SubscriptionPoller` waits on just the subscriptions of the hot
path, takes what is ready and calls their callbacks; the node's executor is still spun now and
then (``service_period``) for everything else (timers, parameter services, cold topics).
"""
from __future__ import annotations

import time
from typing import Sequence

import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription


class SubscriptionPoller:
    """Wait on ``subscriptions`` only; dispatch each message to the subscription's callback."""

    def __init__(self, node, subscriptions: Sequence, executor, service_period: float = 0.02):
        self.node = node
        self.subscriptions = list(subscriptions)
        self.executor = executor
        self.service_period = service_period
        self._wait_set = _rclpy.WaitSet(len(self.subscriptions), 0, 0, 0, 0, 0, node.context.handle)
        self._last_service = 0.0

    def poll(self, timeout_sec: float, service: bool = True) -> int:
        """Wait up to ``timeout_sec`` for hot-path messages; returns how many were handled.

        Also spins the executor without blocking when ``service_period`` has passed (and
        ``service`` is true), so timers and services keep running.
        """
        now = time.monotonic()
        if service and now - self._last_service >= self.service_period:
            self._last_service = now
            self.executor.spin_once(timeout_sec=0)
        ws = self._wait_set
        ws.clear_entities()
        for s in self.subscriptions:
            ws.add_subscription(s.handle)
        ws.wait(int(timeout_sec * 1e9))
        ready = set(ws.get_ready_entities("subscription"))
        # in the given order: callers put what must go first, first
        return sum(self._drain(sub) for sub in self.subscriptions if sub.handle.pointer in ready)

    def take_pending(self) -> int:
        """Handle every message already queued on the subscriptions, without waiting (no wait
        set: one take per subscription when nothing is there); returns how many were handled."""
        return sum(self._drain(sub) for sub in self.subscriptions)

    @staticmethod
    def _drain(sub) -> int:
        """Take and dispatch the messages queued on ``sub`` until it is empty."""
        with_info = sub._callback_type is Subscription.CallbackType.WithMessageInfo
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


def spin_until(node, executor, poller: SubscriptionPoller | None, done, hot: bool = True,
               timeout_sec: float = 0.05) -> None:
    """Spin ``node`` until ``done()``; use the poller while ``hot()`` (a callable) is true."""
    while rclpy.ok() and not done():
        if poller is not None and (hot() if callable(hot) else hot):
            poller.poll(timeout_sec)
        else:
            executor.spin_once(timeout_sec=timeout_sec)
