"""``car teleop``: drive the car from the keyboard, publishing ``cmd_vel`` at a fixed rate.

Publishes ``geometry_msgs/Twist`` (what the simulator subscribes by default), or
``geometry_msgs/TwistStamped`` (frame ``base_link``, stamped with the node's clock: wall time, or
sim time with ``--use-sim-time``) with ``--stamped`` for a simulator started with
``cmd_vel_stamped:=true`` (in realtime the simulator does not use the stamp). The keys
(:mod:`car_tools.teleop_keys`) are teleop_twist_keyboard's; a command is held ``--key-timeout``
seconds after the last key (hold a key to keep driving), then zero is published. The terminal is
put in cbreak mode (no echo, one key at a time, Ctrl-C read as a key) and always restored on exit,
errors and signals included.

Without a terminal on stdin it refuses (exit code 2) unless ``--script KEYS`` gives the keys, one
per publish period (``'i*20 u*10 space*5'``: 2 s forward, 1 s forward-left, stop, at 10 Hz); a
script ends with a stop, published ``--stop-repeats`` times.
"""
from __future__ import annotations

import argparse
import math
import os
import select
import sys
import time

from car_common.bounds import Bounds
from car_common.contract import BASE_FRAME, CMD_VEL
from car_tools.teleop_keys import HELP, QUIT, Teleop, key_names, parse_script


def _positive(name: str, upper: float):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number in (0, {upper:g}], got {text!r}") from None
        if not (math.isfinite(value) and 0 < value <= upper):
            raise argparse.ArgumentTypeError(f"{name} must be in (0, {upper:g}], got {text}")
        return value
    return parse


def _timeout(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--key-timeout must be a number in [0, 60] s, got {text!r}") from None
    if not (math.isfinite(value) and 0 <= value <= 60):
        raise argparse.ArgumentTypeError(f"--key-timeout must be in [0, 60] s, got {text}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    bounds = Bounds()
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = "Keys:\n" + HELP
    parser.add_argument("--speed", type=_positive("--speed", bounds.max_speed), default=0.5,
                        help="linear speed of a move key, m/s (default 0.5)")
    parser.add_argument("--turn", type=_positive("--turn", bounds.max_steering_rate), default=1.0,
                        help="yaw rate of a turn key, rad/s (default 1.0)")
    parser.add_argument("--rate", type=_positive("--rate", 100.0), default=10.0,
                        help="publish rate, Hz (default 10)")
    parser.add_argument("--key-timeout", type=_timeout, default=0.6,
                        help="publish zero this long after the last key, s (default 0.6, above a terminal's "
                             "key-repeat delay; 0: hold the command until the next key)")
    parser.add_argument("--stamped", action="store_true",
                        help="publish geometry_msgs/TwistStamped (simulator with cmd_vel_stamped:=true)")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="--stamped: stamp with sim time (/clock) instead of wall time")
    parser.add_argument("--topic", default=CMD_VEL, help=f"topic (default {CMD_VEL})")
    parser.add_argument("--script", metavar="KEYS", default=None,
                        help="no terminal: these keys, one per publish period ('i*20 u*10 space'), then stop")
    parser.add_argument("--stop-repeats", type=int, default=5, metavar="N",
                        help="after a script or on quit, publish zero N times (default 5)")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the environment's)")
    parser.add_argument("--wait", type=float, default=10.0, metavar="SECONDS",
                        help="--script: wait up to this long for a subscriber before the first key (default 10)")


class Publisher:
    """The teleop node and its cmd_vel publisher, in a context of its own."""

    def __init__(self, topic: str, stamped: bool, use_sim_time: bool = False) -> None:
        import rclpy
        from geometry_msgs.msg import Twist, TwistStamped
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        self.rclpy, self.stamped = rclpy, stamped
        self.context = rclpy.Context()
        # Python keeps SIGINT: Ctrl-C raises KeyboardInterrupt, so the terminal is restored.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, use_sim_time)]
        self.node = rclpy.create_node("teleop", context=self.context, parameter_overrides=overrides)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.msg_type = TwistStamped if stamped else Twist
        self.pub = self.node.create_publisher(self.msg_type, topic, 10)
        self.sent = 0

    def publish(self, v: float, w: float) -> None:
        msg = self.msg_type()
        twist = msg.twist if self.stamped else msg
        twist.linear.x, twist.angular.z = float(v), float(w)
        if self.stamped:
            msg.header.stamp = self.node.get_clock().now().to_msg()
            msg.header.frame_id = BASE_FRAME
        self.pub.publish(msg)
        self.sent += 1

    def spin(self, seconds: float) -> None:
        """Serve the node (sim time) for up to ``seconds``."""
        end = time.monotonic() + max(seconds, 0.0)
        while True:
            self.executor.spin_once(timeout_sec=max(0.0, min(end - time.monotonic(), 0.05)))
            if time.monotonic() >= end:
                return

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def run(args: argparse.Namespace) -> int:
    script = parse_script(args.script) if args.script is not None else None   # ValueError: exit 2
    if not 1 <= args.stop_repeats <= 1000:
        raise ValueError(f"--stop-repeats must be in [1, 1000], got {args.stop_repeats}")
    if script is None and not sys.stdin.isatty():
        print("car teleop: error: stdin is not a terminal; run it in a terminal, or give the keys with "
              "--script KEYS (e.g. --script 'i*20 u*10 space')", file=sys.stderr)
        return 2
    if args.domain_id is not None:
        if not 0 <= args.domain_id <= 232:
            raise ValueError(f"--domain-id must be in [0, 232], got {args.domain_id}")
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    bounds = Bounds()
    state = Teleop(args.speed, args.turn, args.key_timeout, bounds.max_speed, bounds.max_steering_rate)
    if not (math.isfinite(args.wait) and 0 <= args.wait <= 3600):
        raise ValueError(f"--wait must be in [0, 3600] s, got {args.wait}")
    try:
        pub = Publisher(args.topic, args.stamped, args.use_sim_time)
    except Exception as exc:  # noqa: BLE001 - rclpy's refusals (a bad topic name) as one line
        raise ValueError(f"--topic {args.topic!r}: {' '.join(str(exc).split())}") from exc
    period = 1.0 / args.rate
    try:
        if script is not None:
            _run_script(pub, state, script, period, args.wait)
        else:
            _run_terminal(pub, state, period)
    except KeyboardInterrupt:
        pass
    finally:
        try:
            for _ in range(args.stop_repeats):
                pub.publish(0.0, 0.0)
                pub.spin(period)
        finally:
            pub.close()
    print(f"car teleop: stopped ({pub.sent} messages on {args.topic})", file=sys.stderr)
    return 0


def _run_script(pub: Publisher, state: Teleop, keys: list[str], period: float, wait: float) -> None:
    """Keys one per period from a script: no terminal."""
    deadline = time.monotonic() + wait
    while pub.pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        pub.spin(0.05)
    next_s = time.monotonic()
    for key in keys:
        now = time.monotonic()
        state.press(key, now)
        pub.publish(*state.command(now))
        next_s += period
        pub.spin(next_s - time.monotonic())


def _run_terminal(pub: Publisher, state: Teleop, period: float) -> None:
    """Read keys in cbreak mode until Ctrl-C or Ctrl-D, publishing every period."""
    import termios
    import tty

    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        # Ctrl-C and Ctrl-D arrive as keys (quit), with or without a controlling terminal;
        # Ctrl-Z cannot suspend a teleop that is driving.
        attrs = termios.tcgetattr(fd)
        attrs[3] &= ~termios.ISIG
        termios.tcsetattr(fd, termios.TCSADRAIN, attrs)
        print(f"car teleop: publishing {pub.msg_type.__name__} on {pub.pub.topic_name} at {1 / period:g} Hz\n"
              f"{HELP}\n{state.status()}", file=sys.stderr, flush=True)
        next_s = time.monotonic()
        while True:
            now = time.monotonic()
            if now >= next_s:
                pub.publish(*state.command(now))
                next_s = max(next_s + period, now)
            ready, _, _ = select.select([fd], [], [], max(0.0, min(next_s - time.monotonic(), 0.05)))
            if ready:
                data = os.read(fd, 64)
                if not data:
                    return
                for key in key_names(data):
                    if key in QUIT:
                        return
                    now = time.monotonic()
                    if state.press(key, now):
                        v, w = state.command(now)
                        print(f"\r{state.status()}; command {v:+.3g} m/s, {w:+.3g} rad/s    ", end="",
                              file=sys.stderr, flush=True)
            pub.executor.spin_once(timeout_sec=0.0)
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        print("", file=sys.stderr)
