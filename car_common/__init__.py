"""What the world (``car_sim``) and the decisions (``car_control``) both need, in one neutral place.

Pure modules only (no rclpy): physical bounds of the input guard (:mod:`car_common.bounds`).
"""
