name: path_circle_rear_wheel_feedback
description: >-
  Rear-wheel feedback (Paden et al. 2016) steering the rear axle onto the circle of radius 3 m around
  (0, 3), driven counter-clockwise at 1 m/s, wheelbase 1 m, from (0, -0.5, 0, 0), 0.5 m outside it.
  k_theta = 1, k_e = 0.5 (the usual defaults); the steering angle follows phi_des = atan(l omega / v)
  through the servo v2 = 20 (phi_des - phi). The offset decays and the steering settles at
  atan(l / R) = 0.3218 rad with the rear axle on the circle.
vehicle: {model: rear_drive, wheelbase: 1.0, substeps: 4, profile: ideal}
initial_state: [0.0, -0.5, 0.0, 0.0]
duration: 30.0
control_period: 0.001
reference:
  kind: path
  curve: circle
  params: {radius: 3.0, angular_velocity: 0.3333333333333333}
  start_time: 0.0
  direction: forward
strategy:
  name: rear_wheel_feedback
  gains: {speed: 1.0, k_theta: 1.0, k_e: 0.5}
