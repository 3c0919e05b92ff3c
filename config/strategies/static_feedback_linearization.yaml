# Strategy static_feedback_linearization: the chapter's default gains (car_control.strategies.static_feedback_linearization).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/static_feedback_linearization.yaml
controller:
  ros__parameters:
    strategy: static_feedback_linearization
    static_feedback_linearization.delta: 0.5  # Delta: distance of the output point P ahead of the front wheel, m (35); > 0 for forward motion; finite, nonzero
    static_feedback_linearization.k_p1: 2.0  # proportional gain on the x error of P (37), 1/s; finite, > 0
    static_feedback_linearization.k_p2: 2.0  # proportional gain on the y error of P (37), 1/s; finite, > 0
