"""The world's ROS nodes: thin shells around :mod:`car_sim`."""
