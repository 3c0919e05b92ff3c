"""Shared fixtures only: a private ROS domain per test session, process groups that always stop, and
an in-process ROS client (:class:`ros_clients.RosClient`) that always closes."""
from __future__ import annotations

import os
import random

import pytest

from car_tools.processes import ProcessGroup, ros_environment
from ros_clients import RosClient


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


@pytest.fixture
def ros_client(ros_domain_id):
    client = RosClient()
    try:
        yield client
    finally:
        client.close()
