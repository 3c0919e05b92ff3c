"""Issue 13, item 4: drive it yourself. The README's "Drive it by hand" commands, run as written
(the simulator in realtime at its default period, ``car teleop`` with ``--script`` instead of a
keyboard, optionally the planner and the controller), with the car's odometry read by a test
client; cmd_vel as geometry_msgs/Twist by default; the keys of ``car teleop``."""
from __future__ import annotations

import math
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from car_tools.teleop_keys import MOVES, Teleop, key_names, parse_script

#: The README's commands ("Drive it by hand"), word for word.
README_SIMULATOR = "simulator --ros-args -p mode:=realtime"
README_TELEOP = "car teleop"
README_PLANNER = ("planner --ros-args -p reference_kind:=path -p curve:=circle -p duration:=300.0 "
                  "-p 'curve_params:=\"{radius: 3.0}\"' -p use_sim_time:=true")
README_CONTROLLER = ("controller --ros-args --params-file config/strategies/pure_pursuit.yaml "
                     "-p mode:=realtime -p use_sim_time:=true")
ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def command(text: str, *extra: str) -> list[str]:
    """A README command line as argv, its executable from this venv (what scripts/env.sh puts on PATH)."""
    argv = shlex.split(text) + list(extra)
    exe = BIN / argv[0]
    assert exe.is_file(), f"{argv[0]} is not installed in {BIN} (run scripts/setup.sh)"
    return [str(exe), *argv[1:]]


class Car:
    """What the test client sees of the car: the latest odometry and the simulator's diagnostics."""

    def __init__(self, client):
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.count = 0
        self.x = self.y = self.yaw = self.v = math.nan
        self.max_abs_yaw = 0.0
        self.diag: dict[str, str] = {}
        client.node.create_subscription(Odometry, "odom", self.on_odom,
                                        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        client.node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diag, 10)

    def on_odom(self, msg) -> None:
        from car_common.frames import quaternion_to_yaw

        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        self.count += 1
        self.x, self.y, self.v = p.x, p.y, msg.twist.twist.linear.x
        self.yaw = quaternion_to_yaw(q.x, q.y, q.z, q.w)
        self.max_abs_yaw = max(self.max_abs_yaw, abs(self.yaw))

    def on_diag(self, msg) -> None:
        for status in msg.status:
            if status.name == "simulator":
                self.diag = {kv.key: kv.value for kv in status.values}

    def counter(self, key: str) -> int:
        return int(self.diag.get(key, "0"))


def _teleop(processes, client, car: Car, keys: str, timeout: float = 60.0, stamped: bool = False) -> None:
    """Run ``car teleop --script KEYS`` to its end, serving the client meanwhile."""
    proc = processes.start("teleop", command(README_TELEOP, "--script", keys, *(["--stamped"] if stamped else [])))
    assert client.spin_until(lambda: proc.poll() is not None, timeout), "car teleop did not end its script"
    assert proc.returncode == 0, (processes.log_dir / "teleop.log").read_text(errors="replace")


@pytest.mark.ros
def test_these_are_the_readme_commands():
    """The commands run below are the README's "Drive it by hand" ones, as a user copies them."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("### Drive it by hand"):]
    section = section[:section.index("\n### ", 1)]
    lines = [line.split("#")[0].strip() for line in section.splitlines()]
    for cmd in (README_SIMULATOR, README_TELEOP, README_PLANNER, README_CONTROLLER):
        assert cmd in lines, f"the README's 'Drive it by hand' has no line {cmd!r}"


def test_teleop_drives_the_realtime_simulator(processes, ros_client):
    from geometry_msgs.msg import Twist

    processes.start("simulator", command(README_SIMULATOR))
    car = Car(ros_client)
    assert ros_client.spin_until(lambda: car.count > 100, 30.0), "no odometry from the simulator"
    # A non-finite Twist is dropped and counted, never reaches the wheels.
    bad = ros_client.node.create_publisher(Twist, "cmd_vel", 10)
    assert ros_client.spin_until(lambda: bad.get_subscription_count() > 0, 10.0)
    nan = Twist()
    nan.linear.x, nan.angular.z = math.nan, 0.5
    for _ in range(3):
        bad.publish(nan)
        ros_client.spin_for(0.05)
    assert ros_client.spin_until(lambda: car.counter("dropped_non_finite") >= 1, 10.0), car.diag
    assert car.x == 0.0 and car.y == 0.0 and car.v == 0.0
    ros_client.node.destroy_publisher(bad)
    # 2 s forward at 0.5 m/s, 2 s forward-left (yaw rate 1 rad/s), then a stop.
    _teleop(processes, ros_client, car, "i*20 u*20 space*3")
    assert car.diag.get("cmd_vel_type") == "geometry_msgs/msg/Twist"
    ros_client.spin_for(1.0)
    assert car.x > 0.5, f"the car did not drive forward under teleop: x = {car.x} m"
    assert car.max_abs_yaw > 0.5, f"the car did not turn under teleop: max |yaw| = {car.max_abs_yaw} rad"
    assert car.yaw > 0.0, "u turns left (counter-clockwise)"
    assert car.v == 0.0, "teleop's last command (stop) did not stop the car"
    assert all(math.isfinite(v) for v in (car.x, car.y, car.yaw))
    assert ros_client.spin_until(lambda: car.counter("accepted_commands") >= 30, 5.0), car.diag


@pytest.mark.ros
@pytest.mark.slow
def test_teleop_takes_the_car_from_the_controller_and_gives_it_back(processes, ros_client):
    """The optional part: planner and controller (pure pursuit on a 3 m circle, realtime) drive the
    car; while teleop publishes, cmd_vel overrides drive_cmd (here: a stop); after it ends the
    controller drives again."""
    procs = [processes.start("planner", command(README_PLANNER)),
             processes.start("controller", command(README_CONTROLLER))]
    processes.start("simulator", command(README_SIMULATOR))
    car = Car(ros_client)
    assert ros_client.spin_until(lambda: math.hypot(car.x, car.y) > 0.3, 60.0), \
        f"the controller did not drive the car: ({car.x}, {car.y}); {[p.poll() for p in procs]}"
    proc = processes.start("teleop", command(README_TELEOP, "--script", "space*40"))   # 4 s of stop
    stopped = ros_client.spin_until(lambda: car.counter("drive_cmd_overridden") > 0 and car.v == 0.0, 30.0)
    assert stopped, f"teleop's stop did not override the controller: v = {car.v}, {car.diag}"
    held_at = (car.x, car.y)
    ros_client.spin_for(1.0)
    if proc.poll() is None:   # still stopping: the car stands, though the controller still commands
        assert car.v == 0.0 and math.hypot(car.x - held_at[0], car.y - held_at[1]) < 1e-9
    assert ros_client.spin_until(lambda: proc.poll() is not None, 30.0)
    assert ros_client.spin_until(lambda: abs(car.v) > 0.1, 30.0), "the controller did not take the car back"
    assert all(p.poll() is None for p in procs), "planner or controller died"


@pytest.mark.ros
def test_stamped_teleop_drives_a_stamped_simulator_and_a_plain_twist_is_named(processes, ros_client):
    processes.start("simulator", command(README_SIMULATOR, "-p", "cmd_vel_stamped:=true"))
    car = Car(ros_client)
    assert ros_client.spin_until(lambda: car.count > 100, 30.0), "no odometry from the simulator"
    proc = processes.start("teleop", command(README_TELEOP, "--script", "i*60", "--wait", "0"))   # plain Twist, 6 s
    log = processes.log_dir / "simulator.log"
    assert ros_client.spin_until(lambda: "publishes geometry_msgs/msg/Twist on cmd_vel" in log.read_text(), 20.0)
    assert ros_client.spin_until(lambda: proc.poll() is not None, 30.0)
    assert car.x == 0.0 and "cmd_vel_stamped:=false" in log.read_text()
    _teleop(processes, ros_client, car, "i*20 space", stamped=True)
    assert car.x > 0.3, f"TwistStamped from car teleop --stamped did not drive the car: x = {car.x} m"
    assert car.diag.get("cmd_vel_type") == "geometry_msgs/msg/TwistStamped"


@pytest.mark.ros
def test_teleop_in_a_terminal_reads_keys_and_restores_it(ros_env):
    import os
    import pty
    import select
    import termios
    import time

    master, slave = pty.openpty()
    before = termios.tcgetattr(slave)
    proc = subprocess.Popen(command(README_TELEOP), stdin=slave, stdout=slave, stderr=slave, env=ros_env,
                            start_new_session=True)
    out = b""

    def read_until(text: bytes, timeout: float) -> bool:
        nonlocal out
        end = time.monotonic() + timeout
        while text not in out and time.monotonic() < end:
            if select.select([master], [], [], 0.1)[0]:
                out += os.read(master, 4096)
        return text in out

    try:
        assert read_until(b"speed 0.5 m/s", 30.0), out
        during = termios.tcgetattr(slave)
        assert not during[3] & (termios.ICANON | termios.ECHO | termios.ISIG)
        os.write(master, b"i\x1b[Aq")
        assert read_until(b"speed 0.55 m/s, turn 1.1 rad/s", 10.0), out
        os.write(master, b"\x03")   # Ctrl-C: quit
        assert proc.wait(30) == 0
        assert read_until(b"car teleop: stopped", 5.0), out
        assert termios.tcgetattr(slave) == before
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        os.close(master)
        os.close(slave)


def test_teleop_refuses_without_a_terminal():
    proc = subprocess.run(command(README_TELEOP), stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=60, cwd=ROOT)
    assert proc.returncode == 2
    assert "not a terminal" in proc.stderr and "--script" in proc.stderr


@pytest.mark.parametrize("args", [["--script", "i*x"], ["--script", "Q"], ["--speed", "nan"], ["--rate", "0"],
                                  ["--key-timeout", "-1"], ["--script", "i", "--topic", "bad topic!"],
                                  ["--script", "i", "--wait", "-1"]])
def test_teleop_refuses_bad_options(args):
    proc = subprocess.run(command(README_TELEOP, *args), stdin=subprocess.DEVNULL, capture_output=True,
                          text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 2 and args[-2] in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.ros
def test_simulator_refuses_a_non_boolean_cmd_vel_stamped(ros_env):
    proc = subprocess.run(command(README_SIMULATOR, "-p", "cmd_vel_stamped:=1"), env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "'cmd_vel_stamped'" in proc.stderr and "true or false" in proc.stderr


def test_script_tokens_and_terminal_keys():
    assert parse_script("i*3 u space") == ["i", "i", "i", "u", "space"]
    assert parse_script("  ") == []
    for bad in ("i*", "*3", "ii", "Q", "i*1000001"):
        with pytest.raises(ValueError, match="--script"):
            parse_script(bad)
    assert key_names(b"i \x1b[A\x1bOD\x1b,") == ["i", "space", "up", "left", ","]
    assert set(parse_script("up down left right k")) <= set(MOVES)


def test_a_key_is_held_for_the_timeout_then_zero():
    t = Teleop(speed=0.5, turn=1.0, key_timeout=0.6, max_speed=50.0, max_turn=100.0)
    assert t.command(0.0) == (0.0, 0.0)
    t.press("u", 1.0)
    assert t.command(1.5) == (0.5, 1.0)
    assert t.command(1.7) == (0.0, 0.0)
    t.press(",", 2.0)
    assert t.command(2.0) == (-0.5, 0.0)
    t.press("space", 2.1)
    assert t.command(2.1) == (0.0, 0.0)
    for _ in range(200):
        t.press("q", 3.0)
    assert (t.speed, t.turn) == (50.0, 100.0)     # capped at the input guard's bounds
    latched = Teleop(speed=0.5, turn=1.0, key_timeout=0.0, max_speed=50.0, max_turn=100.0)
    latched.press("i", 0.0)
    assert latched.command(1e6) == (0.5, 0.0)
