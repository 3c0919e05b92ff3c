"""Visualizer node (executable ``visualizer``): what a viewer (Foxglove, RViz) needs to draw a run, without tf2.

It listens to the simulator's ``odom`` and ``joint_states`` (paired by stamp, read as serialized
CDR like the controller does) and to the planner's latched references (``reference_spec`` and
``reference_trajectory``, ``reference_path``, ``goal_pose``), and at ``rate`` Hz of SIM time (one
frame each time a state's stamp reaches the next multiple of 1 / rate) publishes, all in frame
``odom``, every header filled and stamped with the sim time of the state drawn:

- ``markers`` (visualization_msgs/MarkerArray): the car's body and wheels, the front ones
  steered by phi (ns ``car``), towing (``trailers``) each trailer's body, axle, wheels and drawbar
  (ns ``trailers``, from the ``hitch_1..hitch_N`` of ``joint_states``), where the reference car is
  now (``reference_point``, trajectory references); the reference path or trajectory as a line
  strip (``reference``) and the goal as an arrow (``goal``), these two at the first frame after
  they change and then every ``reference_period`` s of sim time (a viewer that joins late or
  seeks in a bag still gets them);
- ``base_transform`` (geometry_msgs/TransformStamped): ``odom`` -> ``base_link``. Foxglove reads a
  TransformStamped topic as a transform; with tf2 (RViz) a one-line relay puts it on ``/tf``;
- ``driven_path`` (nav_msgs/Path): the path driven so far, a pose every ``path_spacing`` m (at most
  ``max_path_poses``, halved when full), each pose with its own header.

It is off the control loop: no step waits for it (it publishes nothing the loop reads; ``car run``
only has the simulator wait at t = 0 until it, the recorder and the controller have subscribed,
which is why it also subscribes ``drive_cmd``, best effort, only counting it), it wakes every
``BATCH_PERIOD`` s to take what has queued, and it never sends NaN (malformed or non-finite states
and references are dropped and counted in its log).

Parameters (``--ros-args -p name:=value``; ``visualizer --help`` lists them with their defaults and
valid ranges): ``rate``, ``wheelbase``, ``trailers``, ``path_spacing``, ``max_path_poses``, ``reference_points``,
``reference_period``. A bad value is refused at start-up naming the parameter and its range (exit 2).
"""
from __future__ import annotations

import sys
from collections import Counter
from typing import Any

import rclpy
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry, Path
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from car_common import contract
from car_common.markers import (
    CarGeometry,
    DrivenPath,
    FrameClock,
    Shape,
    car_shapes,
    goal_shape,
    point_shape,
    polyline_shape,
    trailer_shapes,
)
from car_common.parameters import FLOAT_LIST, Spec, help_lines
from car_common.ros import loops
from car_common.ros.codecs import decode_joint_state, decode_odom, hitch_positions, state_from_fields
from car_common.ros.params import declare
from car_common.ros.qos import LATCHED, STREAM_QOS
from car_common.ros.startup import create_node, stop_on_signals
from car_common.trailer_geometry import trailer_headings_from_hitches
from car_control.nodes import visualizer_messages as vm
from car_control.nodes.reference_wire import msg_to_goal, msg_to_path_points, msg_to_trajectory
from car_control.reference.display import path_polyline, trajectory_point, trajectory_polyline
from car_control.reference.spec import is_head_of, spec_to_trajectory
from car_control.state_pairing import StatePairing

#: Wall seconds between wake-ups: the 1 kHz state queues (depth 5000) absorb what arrives meanwhile.
BATCH_PERIOD = 0.01
#: Depth of the visualizer's own publishers (reliable, volatile).
OUTPUT_DEPTH = 10
#: drive_cmd, subscribed only to be counted (see VisualizerNode.__init__).
COUNTED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


def parameter_table() -> list[Spec]:
    return [
        Spec("rate", 20.0, "Frames per second of SIM time (markers, transform, driven path).", "Hz",
             minimum=0.0, exclusive_minimum=True, maximum=1000.0),
        Spec("wheelbase", 1.0, "Wheelbase l of the car drawn (body and wheels in the figures' proportions).", "m",
             minimum=0.0, exclusive_minimum=True, maximum=100.0),
        Spec("trailers", [], "Lengths d_1..d_N of the trailers drawn (hitch to axle; empty: none).", "m",
             type=FLOAT_LIST, minimum=0.0, exclusive_minimum=True, maximum=100.0),
        Spec("path_spacing", 0.05, "Distance between poses kept on driven_path (0: every state).", "m",
             minimum=0.0, maximum=100.0),
        Spec("max_path_poses", 5000, "Most poses on driven_path (every other one is dropped when full).",
             minimum=2, maximum=1_000_000),
        Spec("reference_points", 1000, "Most points of the reference line strip.", minimum=2, maximum=100_000),
        Spec("reference_period", 1.0, "Re-send the reference and goal markers this often (sim time).", "s",
             minimum=0.0, exclusive_minimum=True, maximum=3600.0),
    ]


def help_text() -> str:
    return "\n".join([__doc__, "Parameters (--ros-args -p name:=value):", *help_lines(parameter_table())])


class VisualizerNode(Node):
    def __init__(self) -> None:
        super().__init__("visualizer")
        self.values = v = declare(self, parameter_table())   # ValueError: refused at start-up
        self.geometry = CarGeometry.of_wheelbase(v["wheelbase"])
        self.trailers = tuple(v["trailers"])
        self.frames = FrameClock(max(1, int(round(1e9 / v["rate"]))))
        self.path = DrivenPath(v["path_spacing"], v["max_path_poses"])
        self.reference_period_ns = int(round(v["reference_period"] * 1e9))
        self.dropped: Counter[str] = Counter()
        # As deep as the state queues: a backlog of one topic may be taken before the other's.
        self.pairing: StatePairing[Any, Any] = StatePairing(STREAM_QOS.depth, self.dropped)
        self.latest: tuple[int, tuple[float, float, float, float]] | None = None
        self.published = 0
        self.trajectory: Any = None                  # the reference trajectory (spec or table)
        self.reference: Shape | None = None          # its (or the path's) line strip
        self.goal: Shape | None = None
        self.reference_due = True
        self.next_reference_ns = 0
        self.markers_pub = self.create_publisher(MarkerArray, contract.MARKERS, OUTPUT_DEPTH)
        self.transform_pub = self.create_publisher(TransformStamped, contract.BASE_TRANSFORM, OUTPUT_DEPTH)
        self.path_pub = self.create_publisher(Path, contract.DRIVEN_PATH, OUTPUT_DEPTH)
        self.hot = [self.create_subscription(Odometry, contract.ODOM, self.on_odom, STREAM_QOS, raw=True),
                    self.create_subscription(JointState, contract.JOINT_STATES, self.on_joint_states, STREAM_QOS,
                                             raw=True)]
        # drive_cmd only to be counted: `car run` starts the simulator once odom, joint_states and
        # drive_cmd each have wait_for_subscribers (3) subscribers, the recorder among them; without
        # this one the visualizer could stand in for the recorder and the bag miss the first states.
        # Best effort, depth 1: no step waits for it and nothing piles up.
        self.create_subscription(JointState, contract.DRIVE_CMD, self.on_drive_cmd, COUNTED_QOS, raw=True)
        self.commands_seen = 0
        self.create_subscription(String, contract.REFERENCE_SPEC, self.on_spec, LATCHED)
        self.create_subscription(MultiDOFJointTrajectory, contract.REFERENCE_TRAJECTORY, self.on_trajectory,
                                 LATCHED, raw=True)
        self.create_subscription(Path, contract.REFERENCE_PATH, self.on_path, LATCHED)
        self.create_subscription(PoseStamped, contract.GOAL_POSE, self.on_goal, LATCHED)

    # -- sizes of what is drawn, from the wheelbase ---------------------------------------------
    @property
    def line_width(self) -> float:
        return max(0.005, 0.05 * self.geometry.wheelbase)

    # -- the state --------------------------------------------------------------------------------
    def _drop(self, reason: str) -> None:
        self.dropped[reason] += 1
        if self.dropped[reason] in (1, 10, 100, 1000) or self.dropped[reason] % 10000 == 0:
            self.get_logger().warning(f"dropped {reason} ({self.dropped[reason]} so far)")

    def on_odom(self, data: bytes) -> None:
        odom = decode_odom(data)
        if odom is None:
            return self._drop("malformed_odom")
        pair = self.pairing.add_odom(odom.stamp_ns, odom)
        if pair is not None:
            self.on_state(*pair)

    def on_joint_states(self, data: bytes) -> None:
        joints = decode_joint_state(data)
        if joints is None:
            return self._drop("malformed_joint_states")
        pair = self.pairing.add_joint_states(joints.stamp_ns, joints)
        if pair is not None:
            self.on_state(*pair)

    def on_drive_cmd(self, data: bytes) -> None:
        self.commands_seen += 1

    def on_state(self, odom: Any, joints: Any) -> None:
        stamp = odom.stamp_ns
        self.pairing.forget_before(stamp)
        state, reason = state_from_fields(odom.x, odom.y, odom.qx, odom.qy, odom.qz, odom.qw, joints.name,
                                          joints.position)
        if state is None:
            return self._drop("state_" + reason.replace(" ", "_").replace("'", ""))
        if self.trailers:
            hitches, _ = hitch_positions(joints.name, joints.position, len(self.trailers))
            if hitches is None:
                return self._drop("state_without_hitches")
            state = (*state, *trailer_headings_from_hitches(state[2], hitches))
        if self.latest is not None and stamp == self.latest[0]:
            return   # the simulator re-publishing a state while it waits
        self.path.add(stamp, state[0], state[1], state[2])
        self.latest = (stamp, state)
        if self.frames.due(stamp):
            self.draw(stamp, state)

    # -- the references ---------------------------------------------------------------------------
    def _set_reference(self, xs: list[float], ys: list[float]) -> None:
        self.reference = polyline_shape(xs, ys, self.line_width, self.values["reference_points"])
        self.reference_due = True

    def on_spec(self, msg: String) -> None:
        trajectory, reason = spec_to_trajectory(msg.data)
        if trajectory is None:
            return self._drop(f"reference_spec ({reason})")
        self._take_trajectory(trajectory)

    def on_trajectory(self, data: bytes) -> None:
        trajectory, reason = msg_to_trajectory(data)
        if trajectory is None:
            return self._drop(f"reference_trajectory ({reason})")
        if self.trajectory is not None and is_head_of(trajectory, self.trajectory):
            return   # the head of the spec already drawn
        self._take_trajectory(trajectory)

    def _take_trajectory(self, trajectory: Any) -> None:
        try:
            xs, ys = trajectory_polyline(trajectory, self.values["reference_points"])
        except Exception as exc:  # noqa: BLE001 - a reference that cannot be drawn must not stop the node
            return self._drop(f"reference_trajectory ({type(exc).__name__}: {exc})")
        self.trajectory = trajectory
        self._set_reference(xs, ys)

    def on_path(self, msg: Path) -> None:
        points, reason = msg_to_path_points(msg)
        if points is None:
            return self._drop(f"reference_path ({reason})")
        self.trajectory = None
        self._set_reference(*path_polyline(*points))

    def on_goal(self, msg: PoseStamped) -> None:
        goal, reason = msg_to_goal(msg)
        if goal is None:
            return self._drop(f"goal_pose ({reason})")
        self.goal = goal_shape(goal.x, goal.y, goal.theta, self.geometry.wheelbase)
        self.reference_due = True

    # -- drawing ----------------------------------------------------------------------------------
    def draw(self, stamp: int, state: tuple[float, float, float, float]) -> None:
        """One frame of the state at ``stamp`` (sim ns): markers, transform, driven path."""
        x, y, theta, phi = state[:4]
        shapes = car_shapes(x, y, theta, phi, self.geometry)
        if self.trailers:
            shapes += trailer_shapes(x, y, state[4:], self.trailers, self.geometry)
        markers = vm.marker_array(shapes, stamp)
        if self.trajectory is not None:
            point = trajectory_point(self.trajectory, stamp * 1e-9)
            shape = point_shape(*point, 0.3 * self.geometry.wheelbase) if point is not None else None
            if shape is not None:
                markers.markers.append(vm.marker_of(shape, stamp))
        else:
            markers.markers.append(vm.delete_marker("reference_point", stamp))
        if self.reference_due or stamp >= self.next_reference_ns or stamp < self.next_reference_ns - \
                self.reference_period_ns:
            markers.markers += [vm.marker_of(s, stamp) for s in (self.reference, self.goal) if s is not None]
            self.reference_due = False
            self.next_reference_ns = stamp + self.reference_period_ns
        self.markers_pub.publish(markers)
        self.transform_pub.publish(vm.base_transform(stamp, x, y, theta))
        self.path_pub.publish(vm.driven_path(stamp, self.path.drawn()))
        self.published += 1

    def draw_last(self) -> None:
        """The newest state, if it was not drawn (the end of a run between two frames)."""
        if self.latest is not None and self.latest[0] != self.frames.last_ns:
            self.frames.drawn(self.latest[0])
            self.draw(*self.latest)


def main(argv: list[str] | None = None) -> int:
    # SIGINT and SIGTERM only ask to stop: what is queued is drawn, then the last state.
    node, code = create_node("visualizer", VisualizerNode, argv, help_text,
                             signal_handler_options=SignalHandlerOptions.NO)
    if node is None:
        return code
    stop_requested = stop_on_signals()
    try:
        loops.spin_batched(node, lambda: node.hot, stop_requested, batch_period=BATCH_PERIOD,
                           drain_quiet=0.1, drain_max=1.0)
        node.draw_last()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        extra = f"; dropped {dict(node.dropped)}" if node.dropped else ""
        print(f"visualizer: {node.published} frames{extra}", file=sys.stderr)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
