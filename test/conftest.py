"""Shared fixtures only: a private ROS domain per test session, process groups that always stop, and
an in-process ROS client (:class:`ros_clients.RosClient`) that always closes."""
from __future__ import annotations

import os
import random
import sys

# numpy's libm-exact trigonometry (car_tools.batch_run.EXACT_NUMPY_ENV, as the sweep's workers run):
# the batch path equals the scalar loop bit for bit, also on the chaotic runs of a sweep. It must be
# set before numpy is imported (conftest is imported before any test module); subprocesses inherit it.
_EXACT = {"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}
if "numpy" not in sys.modules:
    for _key, _value in _EXACT.items():
        os.environ.setdefault(_key, _value)

import pytest  # noqa: E402

from car_tools.processes import ProcessGroup, ros_environment  # noqa: E402
from ros_clients import RosClient  # noqa: E402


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


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    """Keep each phase's report on the test item, so a fixture can tell that its test failed."""
    report = yield
    setattr(item, f"report_{report.when}", report)
    return report


@pytest.fixture
def processes(request, ros_env, tmp_path):
    """A ProcessGroup whose processes are stopped when the test ends, pass or fail. When the test
    failed, the exit codes and the tails of the nodes' logs are printed (pytest shows them under
    "Captured stdout teardown"): a failure on a loaded CI machine can then be read afterwards."""
    group = ProcessGroup(ros_env, log_dir=tmp_path / "logs")
    try:
        yield group
    finally:
        call = getattr(request.node, "report_call", None)
        if call is not None and call.failed:
            print("\nthe nodes when the test failed:\n" + group.log_tails(25))
        group.stop_all()


@pytest.fixture
def ros_client(ros_domain_id):
    client = RosClient()
    try:
        yield client
    finally:
        client.close()
