"""Golden-bag regression: replay a recorded lockstep run's odom and joint_states into a fresh
controller and require its commands to equal the recorded ones exactly."""
from __future__ import annotations

import importlib.util
import time

import pytest

pytest.importorskip("rclpy")
from rclpy.serialization import deserialize_message  # noqa: E402

from car_bag import qos as qos_yaml  # noqa: E402
from car_bag import reader, schemas  # noqa: E402
from car_tools.processes import wait_until  # noqa: E402
from test_recorder_node import by_topic, start_recorder  # noqa: E402


@pytest.mark.skipif(importlib.util.find_spec("car_control.nodes.controller_node") is None,
                    reason="car_control/nodes/controller_node.py does not exist yet (golden-bag controller "
                           "regression needs the controller node)")
def test_golden_bag_controller_regression(processes, tmp_path):
    """Record a lockstep run (simulator + controller [+ planner]), then replay the recorded odom
    and joint_states into a fresh controller, one state at a time, and require its commands to
    equal the recorded ones exactly."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    bag = tmp_path / "golden"
    start_recorder(processes, bag, "use_sim_time:=true", name="recorder")
    if importlib.util.find_spec("car_control.nodes.planner_node") is not None:
        processes.start_node("planner", ["-p", "use_sim_time:=true"])
    # reference_timeout (wall s): each controller holds its first state until the latched reference is in,
    # however late a loaded machine delivers it (with the default 1 s it could answer zero commands first).
    controller_params = ["-p", "use_sim_time:=true", "-p", "reference_timeout:=20.0"]
    processes.start_node("controller", controller_params)
    sim = processes.start_node("simulator", ["-p", "mode:=lockstep", "-p", "duration:=1.0",
                                             "-p", "control_period:=0.01", "-p", "wait_for_subscribers:=2"])
    assert sim.wait(90) == 0
    processes.stop("controller")
    time.sleep(0.5)
    assert processes.stop("recorder") == 0
    recorded = by_topic(bag)
    assert recorded.get("/drive_cmd"), "the run produced no commands"

    def key(msg) -> int:
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    recorded_cmds = {}
    for m in recorded["/drive_cmd"]:
        msg = deserialize_message(m.data, JointState)
        recorded_cmds[key(msg)] = list(msg.velocity) + list(msg.position)

    processes.start_node("controller", controller_params, name="fresh_controller")
    rclpy.init()
    node = rclpy.create_node("golden_replay")
    try:
        streams = ("/odom", "/joint_states", "/clock")
        pubs = {}
        for topic, info in reader.topics(bag).items():
            if topic in streams or info.offered_qos_profiles and \
                    info.offered_qos_profiles[0]["durability"] == "transient_local":
                pubs[topic] = node.create_publisher(schemas.message_class(info.type), topic,
                                                    qos_yaml.playback_qos(info.offered_qos_profiles))
        answers = {}
        answer_sub = node.create_subscription(
            JointState, "/drive_cmd", lambda m: answers.__setitem__(key(m), list(m.velocity) + list(m.position)),
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE))
        # The replayed state topics matched by the fresh controller, and its drive_cmd matched by us.
        assert wait_until(lambda: all(pubs[t].get_subscription_count() > 0 for t in streams)
                          and answer_sub.get_publisher_count() > 0, 60), "the fresh controller was not found"
        for m in reader.iter_messages(bag):
            if m.topic in pubs and m.topic not in streams:
                pubs[m.topic].publish(m.data)  # latched references first
        # One group per state time t_k: its /clock, odom and joint_states (first copy of each; the
        # lockstep simulator re-publishes while it waits), published in recorded order, then
        # wait for the fresh controller's answer stamped t_k, re-published every 0.5 s as the
        # simulator does (a stamp answered once is answered again from the controller's cache).
        groups: dict[int, dict[str, bytes]] = {}
        for m in reader.iter_messages(bag, list(streams)):
            msg = deserialize_message(m.data, schemas.message_class(m.type))
            stamp = (msg.clock.sec * 1_000_000_000 + msg.clock.nanosec) if m.topic == "/clock" else key(msg)
            groups.setdefault(stamp, {}).setdefault(m.topic, m.data)
        compared = 0
        for stamp in sorted(groups):
            for topic, data in groups[stamp].items():
                pubs[topic].publish(data)
            if stamp in recorded_cmds:
                deadline = time.monotonic() + 30.0
                again = time.monotonic() + 0.5
                while stamp not in answers and time.monotonic() < deadline:
                    rclpy.spin_once(node, timeout_sec=0.005)
                    if time.monotonic() >= again:
                        for topic, data in groups[stamp].items():
                            pubs[topic].publish(data)
                        again = time.monotonic() + 0.5
                assert answers.get(stamp) == recorded_cmds[stamp], f"command for t={stamp} ns"
                compared += 1
        assert compared > 10
    finally:
        node.destroy_node()
        rclpy.shutdown()
