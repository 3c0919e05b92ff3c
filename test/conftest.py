"""Shared fixtures: a private ROS domain per test session, and process groups that always stop."""
from __future__ import annotations

import os
import random

import pytest

from car_tools.processes import ProcessGroup, ros_environment


def _pick_domain() -> int:
    if os.environ.get("CAR_TEST_DOMAIN_ID"):
        return int(os.environ["CAR_TEST_DOMAIN_ID"])
    # 1..100: valid for Fast DDS' default port mapping; random so parallel sessions rarely meet.
    return random.Random(os.getpid() ^ int.from_bytes(os.urandom(4), "little")).randint(1, 100)


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    domain = _pick_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


@pytest.fixture
def ros_env(ros_domain_id: int) -> dict[str, str]:
    return ros_environment(ros_domain_id)


@pytest.fixture
def processes(ros_env, tmp_path):
    """A ProcessGroup whose processes are stopped when the test ends, pass or fail."""
    group = ProcessGroup(ros_env, log_dir=tmp_path / "logs")
    try:
        yield group
    finally:
        group.stop_all()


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
        import time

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


@pytest.fixture
def ros_client(ros_domain_id):
    client = RosClient()
    try:
        yield client
    finally:
        client.close()
