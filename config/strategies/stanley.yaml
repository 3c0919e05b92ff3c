# Strategy stanley: the chapter's default gains (car_control.strategies.stanley).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/stanley.yaml
controller:
  ros__parameters:
    strategy: stanley
    stanley.path_speed: 1.0  # forward speed, m/s (Stanley drives forward only); finite, > 0
    stanley.k: 0.5  # cross-track gain k in atan(k e / (k_soft + v)), 1/s; finite, > 0
    stanley.k_soft: 1.0  # softening speed k_soft in atan(k e / (k_soft + v)), m/s; finite, > 0
    stanley.max_steering_angle: 1.2  # steering angle the law asks for at most, rad; in (0, 1.5]
    stanley.servo_gain: 20.0  # steering servo gain k_phi: v2 = k_phi (delta - phi), 1/s; finite, > 0
