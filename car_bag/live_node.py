"""``live``: serve a run's topics to Foxglove over its WebSocket protocol (the ``foxglove-sdk`` server).

Every topic of the graph that has a publisher is advertised as a channel (message encoding
``cdr``, schema encoding ``ros2msg`` with the full definition text of car_bag.schemas, the layout
rosbag2's MCAP files use), found again every ``discovery_period``, so topics that appear later
(markers) come through too. A topic is subscribed raw (CDR bytes, nothing decoded) only once a
client subscribes to its channel: with no viewer connected the bridge takes no message from the
run. Subscriptions are best effort (latched topics: reliable and transient local, so a late viewer
still gets the reference), and never slow a publisher down.

Each message goes out with log time = the newest sim time seen; the sim time is the stamp of the
newest ``/clock`` message (or, without ``/clock``, of ``odom``'s header), subscribed while any
client is, and broadcast to the clients at most every ``time_period`` of sim time (the server's
``time`` capability: the app's clock follows the run). SIGINT or SIGTERM stops the server.

Usage: live [--help] --ros-args [-p host:=127.0.0.1] [-p port:=8765] [-p name:=value ...]
"""
from __future__ import annotations

import socket
import struct
import sys
from collections import deque
from typing import Callable

import foxglove
import rclpy
from foxglove import Channel, Schema
from foxglove.websocket import Capability
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as Clock_

from car_bag import qos as qos_yaml
from car_bag import schemas
from car_bag.recorder_node import topic_selected
from car_common import contract
from car_common.parameters import STR_LIST, Spec, help_lines
from car_common.ros import loops
from car_common.ros.params import ParameterUpdates, declare
from car_common.ros.rclpy_private import take_raw
from car_common.ros.startup import create_node, stop_on_signals

#: the default port of Foxglove's WebSocket connection
DEFAULT_PORT = 8765
#: at most this many further messages are taken from a subscription in one callback
DRAIN_LIMIT = 500
#: messages queued per client before the oldest is dropped (the SDK's default, 1024, is 0.25 s of a
#: run's 4000 msg/s: a viewer that stalls briefly would lose its low-rate topics' messages)
BACKLOG = 10_000
#: topics whose stamp is the sim time, in order of preference
TIME_TOPICS = (contract.CLOCK, "/" + contract.ODOM)


def _host_problem(host: str) -> str:
    try:
        socket.getaddrinfo(host, None)
    except (OSError, UnicodeError) as exc:
        return f"{host!r} is not an address of this machine ({exc})"
    return ""


PARAMETERS = [
    Spec("host", "127.0.0.1", "Address the server binds to (loopback by default: only this machine can "
         "connect).", nonempty=True, check=_host_problem, check_text="a host name or IP address"),
    Spec("port", DEFAULT_PORT, "TCP port of the server; 0 = any free port (the log says which).",
         minimum=0, maximum=65535),
    Spec("topics", None, "Topics to serve, e.g. [odom, /clock] (unset = every topic).", type=STR_LIST,
         nonempty=True, optional=True),
    Spec("discovery_period", 0.5, "Look for new topics this often.", "s", minimum=0.0, exclusive_minimum=True),
    Spec("time_period", 0.02, "Broadcast the sim time at most this often, in sim time.", "s", minimum=0.0),
    Spec("qos_depth", 1000, "History depth of each subscription.", "messages", minimum=1),
]


def help_text() -> str:
    return "\n".join([__doc__, "Parameters (--ros-args -p name:=value):", *help_lines(PARAMETERS, 20)])


def port_problem(host: str, port: int) -> str:
    """'' if a server can listen on ``host``:``port`` now, else why not (in use, not an address here)."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as exc:
        return f"cannot serve on {host}: {exc}"
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server does
        try:
            sock.bind(address)
        except OSError as exc:
            return f"cannot serve on {host}:{port}: {exc.strerror or exc}"
    return ""


def stamp_ns(cdr: bytes) -> int | None:
    """The first ``builtin_interfaces/Time`` of a CDR message (``/clock``'s clock, a header's stamp),
    in ns; None if the bytes are too short."""
    if len(cdr) < 12:
        return None
    order = "<" if cdr[1] & 1 else ">"   # the encapsulation kind: odd = little endian
    sec, nanosec = struct.unpack_from(order + "iI", cdr, 4)
    return sec * 1_000_000_000 + nanosec


class _Listener:
    """The server's callbacks (on its own thread): only queue what the ROS thread must do."""

    def __init__(self, requests: deque) -> None:
        self.requests = requests

    def on_subscribe(self, client, channel) -> None:
        self.requests.append(channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        """Nothing to do: subscriptions are kept until the end (see LiveNode.apply_requests)."""


class LiveNode(Node):
    def __init__(self) -> None:
        super().__init__("live")
        p = declare(self, PARAMETERS)
        self.parameters = ParameterUpdates(self, PARAMETERS, p)   # every one read-only: refusals
        self.topics = [self.resolve_topic_name(t.strip()) for t in p["topics"] or []]
        self.qos_depth = p["qos_depth"]
        self.time_period_ns = int(round(p["time_period"] * 1e9))
        problem = port_problem(p["host"], p["port"])
        if problem:
            raise ValueError(f"parameter 'port': {problem}")
        self.requests: deque = deque()
        self.fg_context = foxglove.Context()
        self.channels: dict[str, Channel] = {}
        self.types: dict[str, str] = {}
        self.refused: set[str] = set()
        self.subs: dict[str, object] = {}
        self.wanted: set[str] = set()
        self.sim_time_ns = 0
        self.broadcast_ns: int | None = None
        self.forwarded = 0
        self.server = foxglove.start_server(
            name="car_like_robot", host=p["host"], port=p["port"], capabilities=[Capability.Time],
            server_listener=_Listener(self.requests), context=self.fg_context,
            message_backlog_size=BACKLOG)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(p["discovery_period"], self.discover, clock=steady)
        self._request_timer = self.create_timer(0.02, self.apply_requests, clock=steady)
        # Listen to /clock from the start (depth 1, nothing done with it): ``car run --live`` makes the
        # simulator wait for this subscription before t = 0 (its ``wait_for_nodes``), so the bridge
        # has discovered the simulator before a short lockstep run is over.
        self._presence = self.create_subscription(Clock_, contract.CLOCK, lambda _data: None, 1, raw=True)
        self.get_logger().info(f"serving on ws://{p['host']}:{self.server.port}")
        self.discover()

    @property
    def time_topic(self) -> str | None:
        return next((t for t in TIME_TOPICS if t in self.types), None)

    def discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.channels or name in self.refused:
                continue
            if not topic_selected(name, self.topics, None, None):
                continue
            if len(types) != 1:
                self.get_logger().warn(f"not serving {name}: it has several types {types}")
                self.refused.add(name)
                continue
            if not self.get_publishers_info_by_topic(name):
                continue  # only subscribers so far: wait for a publisher to learn its QoS
            try:
                schemas.message_class(types[0])
                text = schemas.message_definition(types[0])
            except ValueError as exc:
                self.get_logger().warn(f"not serving {name}: {exc}")
                self.refused.add(name)
                continue
            schema = Schema(name=schemas.full_type_name(types[0]), encoding="ros2msg", data=text.encode())
            self.channels[name] = Channel(name, schema=schema, message_encoding="cdr", context=self.fg_context)
            self.types[name] = types[0]
        if self.wanted:
            self.apply_requests()  # the time topic may have appeared

    def apply_requests(self) -> None:
        """Subscribe to what clients asked for, and to the time topic once any client listens.
        Subscriptions are kept until the end (the batched spin holds them)."""
        while self.requests:
            self.wanted.add(self.requests.popleft())
        if self.wanted and self.time_topic is not None:
            self.wanted.add(self.time_topic)
        for name in sorted(self.wanted - set(self.subs)):
            if name in self.types:
                self.subscribe(name)

    def subscribe(self, name: str) -> None:
        offers = [qos_yaml.profile_to_dict(i.qos_profile) for i in self.get_publishers_info_by_topic(name)]
        latched = bool(offers) and all(o["durability"] == "transient_local" for o in offers)
        qos = qos_yaml.recording_qos(offers if latched else [], self.qos_depth)  # [] = best effort, volatile
        msg_class = schemas.message_class(self.types[name])
        forward = self._forwarder(name)
        holder: list = []

        def on_message(data: bytes) -> None:
            forward(data)
            # Take what else is queued now: one executor wake-up per burst (as the recorder).
            for _ in range(DRAIN_LIMIT):
                taken = take_raw(holder[0], msg_class)
                if taken is None:
                    break
                forward(taken[0])

        holder.append(self.create_subscription(msg_class, name, on_message, qos, raw=True))
        self.subs[name] = holder[0]
        self.get_logger().info(f"serving {name} [{self.types[name]}]")

    def _forwarder(self, name: str) -> Callable[[bytes], None]:
        log = self.channels[name].log
        if name != self.time_topic:
            def forward(data: bytes) -> None:
                log(data, log_time=self.sim_time_ns)
                self.forwarded += 1
            return forward

        def forward_time(data: bytes) -> None:
            stamp = stamp_ns(data)
            if stamp is not None:
                self.sim_time_ns = stamp
                last = self.broadcast_ns
                if last is None or stamp < last or stamp - last >= self.time_period_ns:
                    self.server.broadcast_time(stamp)
                    self.broadcast_ns = stamp
            log(data, log_time=self.sim_time_ns)
            self.forwarded += 1
        return forward_time

    def close(self) -> None:
        self.server.stop()


def main(argv: list[str] | None = None) -> int:
    node, code = create_node("live", LiveNode, argv, help_text, signal_handler_options=SignalHandlerOptions.NO)
    if node is None:
        return code
    stop_requested = stop_on_signals()
    try:
        loops.spin_batched(node, lambda: list(node.subs.values()), stop_requested,
                           batch_period=0.01, drain_quiet=0.05, drain_max=0.3)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.close()
        print(f"live: stopped the server after {node.forwarded} messages", file=sys.stderr)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
