# Strategy lqr: the chapter's default gains (car_control.strategies.lqr).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/lqr.yaml
controller:
  ros__parameters:
    strategy: lqr
    lqr.speed: 1.0  # v: drive speed of the rear axle, m/s (negative: reverses along the path); finite
    lqr.period: 0.001  # dt: period the error model is discretised with, s (the run's control period); in (0, 1]
    lqr.q_weights: [1.0, 1.0, 1.0, 1.0]  # Q = diag(q_weights) on (e, e', theta_e, theta_e'); a list of 4 numbers, each finite, >= 0
    lqr.r_weight: 1.0  # R: weight on the steering correction, 1/rad^2; finite, > 0
    lqr.min_speed: 0.05  # below this |v| the gain of this speed is used (guard low_speed), m/s; finite, > 0
    lqr.servo_gain: 20.0  # steering servo gain k_phi: v2 = k_phi (delta - phi), 1/s; finite, > 0
    lqr.max_steering_angle: 1.0  # largest steering angle the law asks for, rad (below pi/2); in (0, 1.5]
    lqr.min_margin: 0.05  # smallest |1 - kappa e| in the rate of theta_e (guard curvature_centre); in (0, 0.5]
