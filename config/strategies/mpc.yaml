# Strategy mpc: the chapter's default gains (car_control.strategies.mpc).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/mpc.yaml
controller:
  ros__parameters:
    strategy: mpc
    mpc.path_speed: 1.0  # desired speed along the path, m/s (the drive speed; negative: backwards along it); in [-10, 10], nonzero m/s
    mpc.horizon: 5  # prediction horizon N, steps; an integer in [1, 50]
    mpc.step: 0.2  # MPC step dt of the discretised model, s; in (0, 2] s
    mpc.replan_period: 0.05  # time between solves, s (0: every control period; the plan is held between); in [0, 2] s
    mpc.q_longitudinal: 1.0  # weight of the along-path position error, 1/m^2; finite, >= 0
    mpc.q_lateral: 1.0  # weight of the lateral position error, 1/m^2; finite, >= 0
    mpc.q_heading: 0.5  # weight of the heading error, 1/rad^2; finite, >= 0
    mpc.r_steer: 0.01  # weight of (delta - atan(l c))^2, the deviation from the feedforward, 1/rad^2; finite, > 0
    mpc.r_steer_rate: 1.0  # weight of (delta_k - delta_{k-1})^2, 1/rad^2; finite, >= 0
    mpc.max_steer: 0.7853981633974483  # |delta| bound, rad (45 deg); in (0, 1.5] rad
    mpc.max_steer_rate: 0.5235987755982988  # |delta'| bound over the horizon, rad/s (30 deg/s); finite, > 0 rad/s
    mpc.linearization: "reference"  # linearise about the reference, or about the previous plan rolled out from the state; one of reference, previous
    mpc.servo_gain: 20.0  # steering servo gain k_phi: v2 = k_phi (delta - phi), 1/s; finite, > 0 1/s
