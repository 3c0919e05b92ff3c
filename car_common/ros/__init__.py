"""What every node needs from ROS: the wire codecs, QoS, parameters, start-up and loops."""
