"""Start the car's nodes as ``car run default`` does, on a machine with a full ROS 2 install.

    ros2 launch car_like_robot car.launch.py [params_file:=FILE] [strategy_params_file:=FILE]
        [use_sim_time:=true|false] [record:=true|false] [visualizer:=true|false] [bag:=DIR]

The simulator, planner, controller, recorder and visualizer (the executables of setup.py) get the parameters
``car run default`` passes them, from the package's ``config/launch/default.yaml`` (one section per
node) and ``config/launch/default_strategy.yaml`` (the controller's strategy and gains); both are
generated from car run's own code and checked against it by test/test_launch_file.py.

- ``params_file``: the nodes' parameters (a file with ``simulator``, ``planner``, ``controller``
  and ``recorder`` sections; each node reads its own);
- ``strategy_params_file``: read by the controller after ``params_file``, e.g. one of the
  package's ``config/strategies/<name>.yaml`` (the strategy's default gains): it must steer along
  the reference kind the planner publishes (the default scenario's is a trajectory);
- ``use_sim_time``: the planner, controller and recorder on the simulator's ``/clock``;
- ``record``: start the recorder (the simulator then waits for it to listen before t = 0);
- ``visualizer``: start the visualizer (markers, ``base_transform``, ``driven_path``; the simulator
  then waits for it too);
- ``bag``: the recorder's bag folder (empty: ``./rosbag2_<date>``).

In lockstep the simulator waits (``wait_for_subscribers``) until the controller, and the recorder
when there is one, listen, so start order does not matter; it exits at the scenario's duration and
its exit ends the launch (the recorder is stopped with SIGINT, which closes the bag), as car run
ends a run. Unlike car run, the launch places no process on a CPU and writes only the bag: with
the scenario beside it (``DIR/bag`` and ``DIR/scenario.yaml``, e.g. a copy of the package's
``config/scenarios/default.yaml``), ``car report DIR/bag`` writes trajectory.csv, metrics.json and
the figures into ``DIR``.
"""
# ruff: noqa: I001 - from the repository root, ruff takes this folder (launch/) for the launch package
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, Shutdown
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = "car_like_robot"
BOOLEAN = ["true", "false"]


def generate_launch_description() -> LaunchDescription:
    """The launch arguments, then the recorder, planner, controller and simulator."""
    config = PathJoinSubstitution([FindPackageShare(PACKAGE), "config", "launch"])
    params_file = LaunchConfiguration("params_file")
    strategy_file = LaunchConfiguration("strategy_params_file")
    record = LaunchConfiguration("record")
    visualizer_on = LaunchConfiguration("visualizer")
    use_sim_time = {"use_sim_time": ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool)}
    # The state's listeners the simulator waits for: the controller (+ the recorder, + the visualizer).
    subscribers = ParameterValue(PythonExpression(["1 + int('", record, "'.lower() in ('true', '1')) + int('",
                                                   visualizer_on, "'.lower() in ('true', '1'))"]),
                                 value_type=int)
    arguments = [
        DeclareLaunchArgument("params_file", default_value=PathJoinSubstitution([config, "default.yaml"]),
                              description="the nodes' parameters: simulator, planner, controller and recorder "
                              "sections (default: those of 'car run default')"),
        DeclareLaunchArgument("strategy_params_file",
                              default_value=PathJoinSubstitution([config, "default_strategy.yaml"]),
                              description="the controller's strategy and gains, read after params_file "
                              "(e.g. config/strategies/<name>.yaml of the package)"),
        DeclareLaunchArgument("use_sim_time", default_value="true", choices=BOOLEAN,
                              description="planner, controller and recorder on the simulator's /clock"),
        DeclareLaunchArgument("record", default_value="true", choices=BOOLEAN,
                              description="record the run's topics into a bag"),
        DeclareLaunchArgument("visualizer", default_value="true", choices=BOOLEAN,
                              description="draw the car: markers, base_transform, driven_path"),
        DeclareLaunchArgument("bag", default_value="",
                              description="the bag folder, new or empty (default: ./rosbag2_<date>)"),
    ]
    recorder = Node(package=PACKAGE, executable="recorder", name="recorder", output="screen",
                    parameters=[params_file, {**use_sim_time,
                                              "output": ParameterValue(LaunchConfiguration("bag"), value_type=str)}],
                    condition=IfCondition(record))
    visualizer = Node(package=PACKAGE, executable="visualizer", name="visualizer", output="screen",
                      parameters=[params_file], condition=IfCondition(visualizer_on))
    planner = Node(package=PACKAGE, executable="planner", name="planner", output="screen",
                   parameters=[params_file, use_sim_time])
    controller = Node(package=PACKAGE, executable="controller", name="controller", output="screen",
                      parameters=[params_file, strategy_file, use_sim_time])
    simulator = Node(package=PACKAGE, executable="simulator", name="simulator", output="screen",
                     parameters=[params_file, {"wait_for_subscribers": subscribers}],
                     on_exit=Shutdown(reason="the simulator reached the end of the run"))
    return LaunchDescription([*arguments, recorder, visualizer, planner, controller, simulator])
