"""``recorder``: record topics of a run into a rosbag2-compatible MCAP bag (see car_bag.writer).

Subscribes raw (CDR bytes, no deserialisation) to every discovered topic, or to a list, a regex,
minus an exclusion regex; the subscription QoS is adapted to the publishers' offers (reliable /
transient-local only if every publisher offers it, so latched topics arrive too). Each message
is written with log time = arrival time on the node clock (sim time under ``use_sim_time``) and
publish time = the DDS source timestamp. SIGINT or SIGTERM closes the bag cleanly.

Usage: recorder [--help] --ros-args -p output:=BAG [-p name:=value ...]

Every parameter is checked before the bag folder is created: a refused one gives one line naming
it and its valid values, exit code 2, and no folder. ``--help`` prints this and starts nothing.
"""
from __future__ import annotations

import os
import re
import sys
from datetime import datetime
from pathlib import Path
from typing import Callable

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from car_bag import qos as qos_yaml
from car_bag import schemas
from car_bag.writer import COMPRESSIONS, BagWriter, compression_type
from car_common.parameters import STR_LIST, Spec, help_lines
from car_common.ros import loops
from car_common.ros.params import ParameterUpdates, declare
from car_common.ros.rclpy_private import parameter_overrides, take_raw
from car_common.ros.startup import create_node, stop_on_signals

#: at most this many further messages are taken from a subscription in one callback
DRAIN_LIMIT = 500
#: topics that are never recorded (ROS internals with hidden names are skipped anyway)
ALWAYS_EXCLUDED = ("/parameter_events",)


def _regex_problem(x: str) -> str:
    """What is wrong with a regular expression ('' if nothing)."""
    try:
        re.compile(x)
    except re.error as exc:
        return str(exc)
    return ""


PARAMETERS = [
    Spec("output", "", "Bag folder to create: one that does not exist or is empty, in a writable place; "
         "empty = ./rosbag2_<date>."),
    Spec("topics", None, "Topics to record, e.g. [odom, /clock] (unset = every topic, or those of regex).",
         type=STR_LIST, nonempty=True, optional=True),
    Spec("regex", "", "Also record the topics matching this regular expression.", check=_regex_problem,
         check_text="a valid regular expression"),
    Spec("exclude", "", "Do not record the topics matching this regular expression.", check=_regex_problem,
         check_text="a valid regular expression"),
    Spec("max_bag_size", 0, "Start a new file of the bag past this size; 0 = never.", "bytes", minimum=0),
    Spec("max_bag_duration", 0.0, "Start a new file of the bag past this span of log time; 0 = never.", "s",
         minimum=0.0),
    Spec("chunk_size", 1 << 20, "Write the chunk in progress when it holds this many bytes.", "bytes",
         minimum=1024),
    Spec("max_chunk_interval", 0.25, "Write the chunk in progress at the latest this long after its first "
         "message (bounds what a SIGKILL loses).", "s", minimum=0.0, exclusive_minimum=True),
    Spec("compression", "none", "Chunk compression.", choices=tuple(COMPRESSIONS)),
    Spec("discovery_period", 0.1, "Look for new topics this often.", "s", minimum=0.0, exclusive_minimum=True),
    Spec("qos_depth", 10000, "History depth of each subscription.", "messages", minimum=1),
]


def help_text() -> str:
    lines = [__doc__, "Parameters (--ros-args -p name:=value):", *help_lines(PARAMETERS, 20)]
    lines.append(f"  {'use_sim_time':20s} default {False!r}: Log times from /clock.")
    return "\n".join(lines)


def output_problem(output: str) -> str:
    """'' if the bag folder ``output`` can be created (or is an empty folder), else why not."""
    path = Path(output)
    if path.exists():
        if not path.is_dir():
            return f"parameter 'output': {output} exists and is not a folder"
        if any(path.iterdir()):
            return f"parameter 'output': {output} already exists and is not empty (give a new folder)"
        return "" if os.access(path, os.W_OK | os.X_OK) else f"parameter 'output': {output} is not writable"
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        return f"parameter 'output': cannot create {output} ({parent} is not a folder)"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"parameter 'output': cannot create {output} ({parent} is not writable)"
    return ""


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
        p = declare(self, PARAMETERS)
        self.parameters = ParameterUpdates(self, PARAMETERS, p)   # every one read-only: refusals
        self.topics = self._topic_names(p["topics"])
        self.regex = re.compile(p["regex"]) if p["regex"] else None
        self.exclude = re.compile(p["exclude"]) if p["exclude"] else None
        self.qos_depth = p["qos_depth"]
        compression_type(p["compression"])  # lz4/zstd installed? (ValueError names 'compression')
        output = p["output"] or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        problem = output_problem(output)
        if problem:
            raise ValueError(problem)
        # Everything is checked: only now is the bag folder created.
        self.writer = BagWriter(
            output, chunk_size=p["chunk_size"], max_chunk_interval=p["max_chunk_interval"],
            max_bag_size=p["max_bag_size"], max_bag_duration=p["max_bag_duration"],
            compression=p["compression"])
        discovery_period = p["discovery_period"]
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

    def _topic_names(self, topics: list[str] | None) -> list[str]:
        """The resolved names of the ``topics`` parameter; ValueError for an explicitly empty list
        or a name that is not a valid topic name."""
        if topics is None:
            if "topics" in parameter_overrides(self):  # -p topics:=[]
                raise ValueError("parameter 'topics' must be a non-empty list of topic names, got []; "
                                 "leave it unset to record every topic")
            return []
        names = []
        for topic in topics:
            try:
                names.append(self.resolve_topic_name(topic.strip()))
            except Exception as exc:  # noqa: BLE001 - rclpy raises RCLError for invalid names
                reason = " ".join(str(exc).split(", at ")[0].split())
                raise ValueError(f"parameter 'topics': {topic!r} is not a valid topic name ({reason})") from None
        return names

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
            for _ in range(DRAIN_LIMIT):
                taken = take_raw(holder[0], msg_class)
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
                 drain_quiet: float = 0.3, drain_max: float = 2.0) -> None:
    """Spin the recorder so that each wake-up takes many messages, until ``stop()``; then drain
    (:func:`car_common.ros.loops.spin_batched` on the recorded topics' subscriptions).

    Waking once per message costs the executor's wait-set round trip for every message (~0.3 ms
    in rclpy), which at 4000 msg/s takes a core from the loop being recorded. Instead the
    recorder waits on its subscriptions only, takes everything queued, then sleeps
    ``batch_period``; the queues (depth ``qos_depth``) hold what arrives meanwhile.
    When asked to stop it keeps taking until nothing has arrived for ``drain_quiet`` seconds, so
    what was queued (or still in flight) when the signal came is in the bag too; and at most
    ``drain_max`` seconds, so publishers that go on publishing (a live system, another run on the
    domain) cannot keep it from closing the bag.
    """
    loops.spin_batched(node, node.subscriptions_by_topic.values, stop, batch_period, drain_quiet, drain_max)


def main(argv: list[str] | None = None) -> int:
    # SIGINT and SIGTERM only ask to stop; the loop then drains the queues and closes the bag.
    node, code = create_node("recorder", RecorderNode, argv, help_text,
                             signal_handler_options=SignalHandlerOptions.NO)
    if node is None:
        return code
    stop_requested = stop_on_signals()
    try:
        spin_batched(node, stop_requested)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.close()
        print(f"recorder: closed {node.writer.folder} with {node.writer.message_count} messages",
              file=sys.stderr)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
