"""ament_python package car_like_robot (also installable with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "car_like_robot"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["car_common", "car_common.*", "car_bag", "car_bag.*", "car_sim", "car_sim.*",
                                    "car_control", "car_control.*", "car_tools", "car_tools.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/config/strategies", glob("config/strategies/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config/launch", glob("config/launch/*.yaml")),
    ],
    package_data={"car_tools": ["scenarios/*.yaml"]},
    # ROS 2 (rclpy, message packages) is deliberately not listed: on a full ROS install it comes
    # from the system; in a plain venv requirements-ros.txt installs the PyPI wheels.
    install_requires=["numpy", "matplotlib", "pyyaml", "mcap"],
    # `car sweep --executor ray` (car_tools/sweep_ray.py): `pip install '.[ray]'`. Pinned exactly: the
    # driver and every node of a cluster must run the same Ray, and Ray's init options change between
    # releases (2.54 removed local_mode). 2.61.0: a cp311 manylinux wheel of 81 MB, 246 MB installed.
    extras_require={"ray": ["ray==2.61.0"]},
    zip_safe=True,
    maintainer="car_like_robot developers",
    maintainer_email="dev@car-like-robot.invalid",
    description="Feedback control of a nonholonomic car-like robot (De Luca, Oriolo, Samson) on ROS 2",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "live = car_bag.live_node:main",
            "simulator = car_sim.nodes.simulator_node:main",
            "planner = car_control.nodes.planner_node:main",
            "controller = car_control.nodes.controller_node:main",
            "recorder = car_bag.recorder_node:main",
            "visualizer = car_control.nodes.visualizer_node:main",
            "car = car_tools.cli:main",
        ],
    },
)
