"""Recording to rosbag2-compatible MCAP, reading, recovery and replay."""
