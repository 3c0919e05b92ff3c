# Strategy trailer_dynamic_feedback_linearization: the chapter's default gains (car_control.strategies.trailer_dynamic_feedback_linearization).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/trailer_dynamic_feedback_linearization.yaml
controller:
  ros__parameters:
    strategy: trailer_dynamic_feedback_linearization
    trailer_dynamic_feedback_linearization.pole: 2.0  # all poles of the two (n-1)-th order error chains at -pole, 1/s; finite, > 0 1/s
    trailer_dynamic_feedback_linearization.xi1_threshold: 0.05  # |xi1| (the last axle's speed along the frame heading) below which xi1 is reset to it, m/s; finite, > 0 m/s
    trailer_dynamic_feedback_linearization.frame_switch: 0.7853981633974483  # |theta_N - frame heading| above which the output frame turns to theta_N, rad; in (0, 1.4] rad
    trailer_dynamic_feedback_linearization.chained_margin: 0.05  # smallest distance of |beta_i| and |phi| from pi/2 at which the law still runs (else a stop, guard chained_domain), rad; in (0, 0.5] rad
    trailer_dynamic_feedback_linearization.hitch_limit: 1.2  # hitch-angle limit: a command that would grow some |beta_i| >= this is replaced by a recovery, forward with the steering straightened (guard hitch_limit), rad; in (0, pi/2) rad
