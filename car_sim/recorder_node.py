"""``recorder``: record topics of a run into a rosbag2-compatible MCAP bag (see car_sim.bag.writer).

Subscribes raw (CDR bytes, no deserialisation) to every discovered topic, or to a list, a regex,
minus an exclusion regex; the subscription QoS is adapted to the publishers' offers (reliable /
transient-local only if every publisher offers it, so latched topics arrive too). Each message
is written with log time = arrival time on the node clock (sim time under ``use_sim_time``) and
publish time = the DDS source timestamp. SIGINT or SIGTERM closes the bag cleanly.

Parameters: ``output`` (bag folder), ``topics`` (string list, empty = all), ``regex``,
``exclude`` (regex), ``max_bag_size`` (bytes, 0 = no split), ``max_bag_duration`` (s, 0 = none),
``chunk_size`` (bytes), ``max_chunk_interval`` (s), ``compression`` (none|lz4|zstd),
``discovery_period`` (s), ``qos_depth`` (subscription history depth), ``use_sim_time``.
"""
from __future__ import annotations

import re
import signal
import sys
import time
from datetime import datetime
from typing import Callable

import rclpy
import rclpy.executors
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from car_sim.fast_wait import SubscriptionPoller
from car_sim.bag import qos as qos_yaml
from car_sim.bag import schemas
from car_sim.bag.writer import BagWriter

#: at most this many further messages are taken from a subscription in one callback
DRAIN_LIMIT = 500
#: topics that are never recorded (ROS internals with hidden names are skipped anyway)
ALWAYS_EXCLUDED = ("/parameter_events",)


def topic_selected(name: str, topics: list[str], regex: re.Pattern | None,
                   exclude: re.Pattern | None) -> bool:
    """rosbag2's selection: all topics if neither a list nor a regex is given, else the listed
    ones and the regex matches; then minus the exclusion regex. Hidden names are skipped."""
    if any(part.startswith("_") for part in name.split("/") if part):
        return False
    if name in ALWAYS_EXCLUDED:
        return False
    if exclude is not None and exclude.fullmatch(name):
        return False
    if not topics and regex is None:
        return True
    return name in topics or (regex is not None and regex.fullmatch(name) is not None)


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        self.declare_parameter("output", "")
        self.declare_parameter("topics", Parameter.Type.STRING_ARRAY)
        self.declare_parameter("regex", "")
        self.declare_parameter("exclude", "")
        self.declare_parameter("max_bag_size", 0)
        self.declare_parameter("max_bag_duration", 0.0)
        self.declare_parameter("chunk_size", 1 << 20)
        self.declare_parameter("max_chunk_interval", 0.25)
        self.declare_parameter("compression", "none")
        self.declare_parameter("discovery_period", 0.1)
        self.declare_parameter("qos_depth", 10000)
        param = self.get_parameter
        output = param("output").value or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        try:
            topics = list(param("topics").value or [])
        except Exception:
            topics = []
        self.topics = [self.resolve_topic_name(t) for t in topics if t]
        regex, exclude = param("regex").value, param("exclude").value
        try:
            self.regex = re.compile(regex) if regex else None
            self.exclude = re.compile(exclude) if exclude else None
        except re.error as exc:
            raise ValueError(f"regex/exclude is not a valid regular expression: {exc}") from None
        discovery_period = float(param("discovery_period").value)
        if not discovery_period > 0:
            raise ValueError(f"discovery_period must be > 0 s, got {discovery_period}")
        self.qos_depth = int(param("qos_depth").value)
        if self.qos_depth < 1:
            raise ValueError(f"qos_depth must be >= 1, got {self.qos_depth}")
        self.writer = BagWriter(
            output, chunk_size=int(param("chunk_size").value),
            max_chunk_interval=float(param("max_chunk_interval").value),
            max_bag_size=int(param("max_bag_size").value),
            max_bag_duration=float(param("max_bag_duration").value),
            compression=str(param("compression").value))
        self.subscriptions_by_topic: dict[str, object] = {}
        self.refused: set[str] = set()
        self.received = 0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(discovery_period, self.discover, clock=steady)
        # A quiet topic's chunk in progress still reaches the disk within max_chunk_interval.
        self._flush_timer = self.create_timer(
            max(0.01, self.writer.max_chunk_interval / 4), self.writer.flush_if_due, clock=steady)
        self.get_logger().info(f"recording to {self.writer.folder}")
        self.discover()

    def discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.subscriptions_by_topic or name in self.refused:
                continue
            if not topic_selected(name, self.topics, self.regex, self.exclude):
                continue
            if len(types) != 1:
                self.get_logger().warn(f"not recording {name}: it has several types {types}")
                self.refused.add(name)
                continue
            self.subscribe(name, types[0])

    def subscribe(self, name: str, type_name: str) -> None:
        infos = self.get_publishers_info_by_topic(name)
        if not infos:
            return  # only subscribers so far: wait for a publisher to learn its QoS
        try:
            msg_class = schemas.message_class(type_name)
            offers = [qos_yaml.profile_to_dict(i.qos_profile) for i in infos]
            type_hash = str(infos[0].topic_type_hash) if infos[0].topic_type_hash else ""
            if not type_hash.startswith("RIHS01_"):
                type_hash = schemas.type_hash(type_name)
            self.writer.add_topic(name, type_name, offers, type_hash)
        except ValueError as exc:
            self.get_logger().warn(f"not recording {name}: {exc}")
            self.refused.add(name)
            return
        write = self.writer.write
        clock = self.get_clock()
        holder: list = []

        def on_message(data: bytes, info: dict) -> None:
            write(name, data, clock.now().nanoseconds, info.get("source_timestamp") or 0,
                  info.get("publication_sequence_number") or 0)
            # Drain what else is queued on this subscription now: one executor wake-up per
            # burst instead of per message (the executor's wait-set round trip dominates).
            handle = holder[0].handle
            for _ in range(DRAIN_LIMIT):
                with handle:
                    taken = handle.take_message(msg_class, True)
                if taken is None:
                    break
                data, info = taken
                write(name, data, clock.now().nanoseconds, info.get("source_timestamp") or 0,
                      info.get("publication_sequence_number") or 0)

        holder.append(self.create_subscription(
            msg_class, name, on_message, qos_yaml.recording_qos(offers, self.qos_depth), raw=True))
        self.subscriptions_by_topic[name] = holder[0]
        self.get_logger().info(f"recording {name} [{type_name}]")

    def close(self) -> None:
        self.writer.close()


def spin_batched(node: "RecorderNode", stop: Callable[[], bool], batch_period: float = 0.005,
                 drain_quiet: float = 0.3) -> None:
    """Spin the recorder so that each wake-up takes many messages, until ``stop()``; then drain.

    Waking once per message costs the executor's wait-set round trip for every message (~0.3 ms
    in rclpy), which at 4000 msg/s takes a core from the loop being recorded. Instead the
    recorder waits on its subscriptions only (SubscriptionPoller), takes everything queued, then
    sleeps ``batch_period``; the queues (depth ``qos_depth``) hold what arrives meanwhile.
    When asked to stop it keeps taking until nothing has arrived for ``drain_quiet`` seconds, so
    what was queued (or still in flight) when the signal came is in the bag too.
    """
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    poller: SubscriptionPoller | None = None
    known = -1
    quiet_since: float | None = None
    while rclpy.ok():
        subs = list(node.subscriptions_by_topic.values())
        # With use_sim_time the node clock follows /clock through the time source's own
        # subscription: take it first in every batch so log times are current.
        clock_sub = getattr(node._time_source, "_clock_sub", None)
        if clock_sub is not None:
            subs.insert(0, clock_sub)
        if len(subs) != known:
            known = len(subs)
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
            if handled:
                quiet_since = None
            elif quiet_since is None:
                quiet_since = now
            elif now - quiet_since >= drain_quiet:
                return
        else:
            time.sleep(batch_period)


def main(argv: list[str] | None = None) -> int:
    # SIGINT and SIGTERM only ask to stop; the loop then drains the queues and closes the bag.
    stop_requested: list[int] = []
    rclpy.init(args=argv if argv is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop_requested.append(signum))
    node = None
    try:
        node = RecorderNode()
        spin_batched(node, lambda: bool(stop_requested))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as exc:
        print(f"recorder: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.close()
            print(f"recorder: closed {node.writer.folder} with {node.writer.message_count} messages",
                  file=sys.stderr)
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
