"""Clients the tests use to talk to ROS processes from the test process (helpers, not fixtures).

Import them normally (``from ros_clients import RosClient``); the ``ros_client`` fixture of
``conftest.py`` gives one that is closed when the test ends.
"""
from __future__ import annotations

import time


class RosClient:
    """An rclpy node in the test process, in its own context (no global rclpy state)."""

    def __init__(self, name: str = "test_client"):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout: float) -> bool:
        """Spin until ``predicate()`` is true; False if ``timeout`` (s) passed first."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return bool(predicate())

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
