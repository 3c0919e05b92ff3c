description: >-
  The shipped benchmark of issue 12: which law for which task, under which non-ideality. Tracking
  (circle, sinusoid, figure eight: the chapter's three trajectory laws), path following (a circle of
  radius 3 m: the chapter's two path laws and the five baselines, MPC included) and parking (the
  three park_* scenarios: Reeds-Shepp path + input scaling, smooth and non-smooth time-varying
  feedback), each non-ideality at two levels, one at a time, 6 seeds (start offsets up to 0.1 m /
  0.1 rad and the noise seed). The controller runs at 100 Hz (control_period 0.01 s, as on a real
  car; the chapter's figures use 1 ms), the car is integrated by RK4 in 4 substeps of 2.5 ms; LQR is
  designed at that period. Durations: circle and eight 20 s, sinusoid 10 s (success: RMS error of the
  steered point over the last 5 s below 2 cm), path circle 30 s (RMS over the last 10 s below 2 cm,
  as the README's baseline table), parking 60 s (within 5 cm of the goal over the whole last 5 s: parked, not
  passing through); errors of
  the TRUE car, so sensing noise only counts through what the controller does with it. 19 task x
  strategy pairs x 9 conditions x 6 seeds = 1026 runs.
set: {control_period: 0.01}
tasks:
  - name: circle
    scenario: fig12_dynfl_circle
    set: {duration: 20.0}
    success: {metric: rms_after, threshold: 0.02, after: 5.0}
    strategies:
      - {name: dynfl, strategy: dynamic_feedback_linearization}
      - {name: staticfl, strategy: static_feedback_linearization}
      - {name: approxlin, strategy: approximate_linearization}
  - name: sinusoid
    scenario: fig05_approxlin_sinusoid
    success: {metric: rms_after, threshold: 0.02, after: 5.0}
    strategies:
      - {name: approxlin, strategy: approximate_linearization}
      - {name: dynfl, strategy: dynamic_feedback_linearization}
      - {name: staticfl, strategy: static_feedback_linearization}
  - name: eight
    scenario: fig16_dynfl_eight
    set: {duration: 20.0}
    success: {metric: rms_after, threshold: 0.02, after: 5.0}
    strategies:
      - {name: dynfl, strategy: dynamic_feedback_linearization}
      - {name: staticfl, strategy: static_feedback_linearization}
      - {name: approxlin, strategy: approximate_linearization}
  - name: path_circle
    set: {duration: 30.0}
    success: {metric: rms_after, threshold: 0.02, after: 10.0}
    strategies:
      - {name: input_scaling, scenario: path_circle_input_scaling_path_following}
      - {name: smooth_tv, scenario: path_circle_smooth_time_varying}
      - {name: pure_pursuit, scenario: path_circle_pure_pursuit}
      - {name: stanley, scenario: path_circle_stanley}
      - {name: rear_wheel, scenario: path_circle_rear_wheel_feedback}
      - {name: lqr, scenario: path_circle_lqr, gains: {period: 0.01}}
      - {name: mpc, scenario: path_circle_mpc}
  - name: park
    set: {duration: 60.0}
    success: {metric: max_after, threshold: 0.05, after: 5.0}
    strategies:
      - {name: reeds_shepp, scenario: park_reeds_shepp}
      - {name: smooth_tv, scenario: park_smooth_time_varying}
      - {name: nonsmooth_tv, scenario: park_nonsmooth_time_varying}
nonidealities:
  rate_limit:
    "3": {vehicle.actuators.steering_rate_limit: 3.0}
    "1": {vehicle.actuators.steering_rate_limit: 1.0}
  lag:
    "0.05": {vehicle.actuators.steering_time_constant: 0.05}
    "0.2": {vehicle.actuators.steering_time_constant: 0.2}
  delay:
    "0.02": {vehicle.actuators.command_delay: 0.02}
    "0.1": {vehicle.actuators.command_delay: 0.1}
  noise:
    "1cm": {vehicle.noise.position_std: 0.01, vehicle.noise.heading_std: 0.005}
    "5cm": {vehicle.noise.position_std: 0.05, vehicle.noise.heading_std: 0.02}
seeds:
  count: 6
  perturbation: {x: 0.1, y: 0.1, theta: 0.1, phi: 0.0}
