"""The decisions' ROS nodes: thin shells around :mod:`car_control`."""
