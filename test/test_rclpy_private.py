"""car_common.ros.rclpy_private: the version guard on rclpy's private API, and the signal guard
condition that lets Ctrl-C wake a blocked wait (as rclpy's wait_for_message does)."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("rclpy")

from car_common.ros import rclpy_private  # noqa: E402
from car_common.ros.rclpy_private import KNOWN_MAJORS, private_api_problem  # noqa: E402


def test_the_installed_rclpy_is_a_known_major_with_the_private_api():
    version = rclpy_private.rclpy_version()
    assert int(version.split(".")[0]) in KNOWN_MAJORS, version
    assert private_api_problem() == ""
    rclpy_private.require_private_api()  # does not raise


@pytest.mark.parametrize("version", ["99.0.0", "2.0.1", "", "rolling"])
def test_an_unknown_major_is_refused_with_a_message_naming_it(version):
    problem = private_api_problem(version)
    assert "not a known major version" in problem
    assert (version or "(unknown version)") in problem and "7 (jazzy)" in problem


def test_require_private_api_raises_the_reason(monkeypatch):
    monkeypatch.setattr(rclpy_private, "rclpy_version", lambda: "99.1.0")
    with pytest.raises(RuntimeError, match="rclpy 99.1.0 is not a known major version"):
        rclpy_private.require_private_api()


SIGNAL_WAKE = textwrap.dedent("""
    import os, signal, threading
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from car_common.ros.loops import SubscriptionPoller

    seen = []
    signal.signal(signal.SIGINT, lambda signum, frame: seen.append(signum))  # rclpy chains to it
    rclpy.init()
    node = rclpy.create_node("signal_wake")
    sub = node.create_subscription(String, "signal_wake_never_published", lambda msg: None, 1)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    poller = SubscriptionPoller(node, [sub], executor)
    threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
    handled = poller.poll(-1, service=False)  # no timeout: only the signal can end this wait
    print("woke", handled, poller.signalled, seen == [signal.SIGINT])
    poller.close()
    poller.close()  # twice, and after the context was shut down: harmless
""")


def test_ctrl_c_wakes_a_wait_that_has_no_timeout(ros_env):
    """Without the signal guard condition the wait below never returns (no message, no timeout)
    and the process is killed by ``timeout``; with it, SIGINT ends the wait at once."""
    try:
        out = subprocess.run([sys.executable, "-c", SIGNAL_WAKE], env=ros_env, capture_output=True, text=True,
                             timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail("SIGINT did not wake the blocked wait")
    assert out.returncode == 0, out.stderr
    # 0 messages, ended by the signal, and the Python handler ran too (rclpy chains to it)
    assert out.stdout.split() == ["woke", "0", "True", "True"], out.stdout + out.stderr


def test_the_other_private_accessors_on_a_live_node(ros_domain_id):
    """take_raw, clock_subscription and parameter_overrides read what rclpy keeps privately."""
    import time

    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    context = rclpy.Context()
    rclpy.init(context=context, args=["x", "--ros-args", "-p", "use_sim_time:=true", "-p", "undeclared:=3"])
    try:
        node = rclpy.create_node("private_accessors", context=context)
        assert rclpy_private.parameter_overrides(node)["undeclared"].value == 3
        assert rclpy_private.clock_subscription(node) is not None  # use_sim_time: the /clock subscription
        node.set_parameters([Parameter("use_sim_time", value=False)])
        assert rclpy_private.clock_subscription(node) is None
        qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
        sub = node.create_subscription(String, "private_take", lambda data: None, qos, raw=True)
        pub = node.create_publisher(String, "private_take", qos)
        pub.publish(String(data="hello"))
        deadline, taken = time.monotonic() + 10, None
        while taken is None and time.monotonic() < deadline:
            taken = rclpy_private.take_raw(sub, String)
            time.sleep(0.01)
        from rclpy.serialization import deserialize_message
        assert taken is not None and deserialize_message(taken[0], String).data == "hello"
        assert rclpy_private.take_raw(sub, String) is None
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
