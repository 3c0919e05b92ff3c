# Strategy dynamic_feedback_linearization: the chapter's default gains (car_control.strategies.dynamic_feedback_linearization).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/dynamic_feedback_linearization.yaml
controller:
  ros__parameters:
    strategy: dynamic_feedback_linearization
    dynamic_feedback_linearization.form: "chained"  # chained: (42)-(44) on the chained form; car: (51)-(52) on the car model; general: Proposition 1 (50) on the (2,n) chained form with n = 4; one of chained, car, general
    dynamic_feedback_linearization.k_a: 15.0  # gain on the acceleration error in (43), 1/s; finite, > 0
    dynamic_feedback_linearization.k_v: 75.0  # gain on the velocity error in (43), 1/s^2; finite, > 0
    dynamic_feedback_linearization.k_p: 125.0  # gain on the position error in (43), 1/s^3; finite, > 0
    dynamic_feedback_linearization.xi_init: "reference"  # initial compensator state: reference (exact reproduction, (44)/(52)) or the gain xi0; one of reference, xi0
    dynamic_feedback_linearization.xi0: [1.0, 0.0]  # initial (xi1 m/s, xi2 m/s^2) when xi_init = xi0 (chapter Fig. 9: (1, 0)); a list of 2 numbers, each finite
    dynamic_feedback_linearization.xi1_threshold: 0.05  # |xi1| below which xi1 is reset, m/s; finite, > 0
    dynamic_feedback_linearization.xi1_reset: "threshold"  # value xi1 is reset to: the threshold (with xi1's sign) or the reference's u_d1/v_d1; one of threshold, reference
    dynamic_feedback_linearization.chained_margin: 0.05  # smallest |cos(theta)| used in the chained transform (8)-(9); in (0, 1]
