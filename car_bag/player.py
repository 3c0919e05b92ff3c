"""``car play BAG``: publish a bag's messages onto their topics in log-time order.

Each topic gets a publisher with the QoS its recorded publishers offered (reliability and
durability, so latched topics are replayed latched). Messages are published raw (the recorded CDR
bytes) at ``log time / rate`` after the start; ``--start-offset`` skips the first seconds,
``--topics`` selects topics, ``--loop`` repeats, and ``--clock`` publishes ``/clock`` with each
message's log time (the bag's own ``/clock`` is then not replayed).
"""
from __future__ import annotations

import argparse
import time

from car_bag import qos as qos_yaml
from car_bag import reader, schemas


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="bag folder or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (> 0)")
    parser.add_argument("--loop", action="store_true", help="play again and again")
    parser.add_argument("--topics", nargs="*", default=None, help="only these topics")
    parser.add_argument("--start-offset", type=float, default=0.0,
                        help="skip this many seconds of log time from the bag's start")
    parser.add_argument("--clock", action="store_true", help="publish /clock from the log times")
    parser.add_argument("--delay", type=float, default=0.5,
                        help="s to wait after creating the publishers (discovery) before playing")
    parser.add_argument("--ros-args", nargs=argparse.REMAINDER, default=[], dest="ros_args",
                        help="ROS arguments (e.g. -r __ns:=/car1)")


def _check(args: argparse.Namespace) -> None:
    if not args.rate > 0:
        raise ValueError(f"--rate must be > 0, got {args.rate}")
    if args.start_offset < 0:
        raise ValueError(f"--start-offset must be >= 0 s, got {args.start_offset}")
    if args.delay < 0:
        raise ValueError(f"--delay must be >= 0 s, got {args.delay}")


def play(node, bag: str, rate: float = 1.0, topics: list[str] | None = None,
         start_offset: float = 0.0, clock: bool = False, loop: bool = False,
         delay: float = 0.5, should_stop=lambda: False) -> int:
    """Play ``bag`` through ``node``'s publishers; returns the number of messages published."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    infos = reader.topics(bag)
    if topics is not None:  # relative names (odom) mean the bag's absolute ones (/odom)
        topics = [t if t.startswith("/") or t in infos else "/" + t for t in topics]
    selected = [t for t in infos if topics is None or t in topics]
    if topics is not None:
        unknown = sorted(set(topics) - set(infos))
        if unknown:
            raise ValueError(f"topics not in the bag: {', '.join(unknown)}; "
                             f"the bag has {', '.join(sorted(infos))}")
    if clock and "/clock" in selected:
        selected.remove("/clock")
    publishers = {}
    for name in selected:
        info = infos[name]
        publishers[name] = node.create_publisher(
            schemas.message_class(info.type), name, qos_yaml.playback_qos(info.offered_qos_profiles))
    clock_pub = node.create_publisher(Clock, "/clock", 100) if clock else None
    start_ns = min((i for i in [_first_log_time(bag)] if i is not None), default=0)
    begin_ns = start_ns + int(start_offset * 1e9)
    time.sleep(delay)
    published = 0
    while True:
        wall_start = time.monotonic()
        first_ns = None
        for message in reader.iter_messages(bag, selected, start_ns=begin_ns):
            if should_stop():
                return published
            if first_ns is None:
                first_ns = message.log_time_ns
            target = wall_start + (message.log_time_ns - first_ns) * 1e-9 / rate
            wait = target - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            if clock_pub is not None:
                ns = message.log_time_ns
                clock_pub.publish(Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
            publishers[message.topic].publish(message.data)
            published += 1
        if not loop or first_ns is None:
            return published


def _first_log_time(bag: str) -> int | None:
    for message in reader.iter_messages(bag):
        return message.log_time_ns
    return None


def run(args: argparse.Namespace) -> int:
    _check(args)
    reader.bag_files(args.bag)  # a damaged bag: one line (BagError) before ROS starts
    import rclpy
    rclpy.init(args=["car_play", "--ros-args", *args.ros_args] if args.ros_args else None)
    node = rclpy.create_node("bag_player")
    try:
        count = play(node, args.bag, rate=args.rate, topics=args.topics,
                     start_offset=args.start_offset, clock=args.clock, loop=args.loop,
                     delay=args.delay, should_stop=lambda: not rclpy.ok())
        print(f"car play: published {count} messages")
        time.sleep(0.2)  # let reliable deliveries finish before the publishers go
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
