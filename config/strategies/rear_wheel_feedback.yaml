# Strategy rear_wheel_feedback: the chapter's default gains (car_control.strategies.rear_wheel_feedback).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/rear_wheel_feedback.yaml
controller:
  ros__parameters:
    strategy: rear_wheel_feedback
    rear_wheel_feedback.speed: 1.0  # v: drive speed of the rear axle, m/s (negative: reverses along the path); finite
    rear_wheel_feedback.k_theta: 1.0  # k_theta: yaw rate per radian of heading error per m/s, 1/m (Paden et al. 2016); finite, > 0
    rear_wheel_feedback.k_e: 0.5  # k_e: yaw rate per metre of lateral error per m/s, 1/m^2 (Paden et al. 2016); finite, > 0
    rear_wheel_feedback.servo_gain: 20.0  # steering servo gain k_phi: v2 = k_phi (delta - phi), 1/s; finite, > 0
    rear_wheel_feedback.max_steering_angle: 1.0  # largest steering angle the law asks for, rad (below pi/2); in (0, 1.5]
    rear_wheel_feedback.min_margin: 0.05  # smallest |1 - kappa e| in the feedforward (guard curvature_centre); in (0, 0.5]
