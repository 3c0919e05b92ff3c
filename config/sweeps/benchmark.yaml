description: >-
  The shipped benchmark of issue 12: which law for which task, under which non-ideality. Tracking
  (circle, sinusoid, figure eight: the three trajectory strategies), path following (the
  path_circle task: the 7 path followers) and parking (the three park_* scenarios), each
  non-ideality at two levels, one at a time, 6 seeds (start offsets up to 0.1 m / 0.1 rad, noise
  seed). Runs are SHORTER than the shipped scenarios to keep the sweep affordable: tracking 15 s
  (sinusoid 10 s), path following 20 s, parking 30 s (the park_* scenarios run 60 s), so a success
  here is "converged within that time". 19 task x strategy pairs x 9 conditions x 6 seeds = 1026 runs,
  16.8 million control steps. Measured with the scalar headless runner, --workers 2, on the 2-core
  machine shared with other jobs: about 21 min (1026 runs; --limit 40 took 38 s).
tasks:
  - name: circle
    scenario: fig12_dynfl_circle
    set: {duration: 15.0}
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
    set: {duration: 15.0}
    success: {metric: rms_after, threshold: 0.02, after: 5.0}
    strategies:
      - {name: dynfl, strategy: dynamic_feedback_linearization}
      - {name: staticfl, strategy: static_feedback_linearization}
      - {name: approxlin, strategy: approximate_linearization}
  - name: path_circle
    set: {duration: 20.0}
    success: {metric: rms_after, threshold: 0.02, after: 10.0}
    strategies:
      - {name: input_scaling, scenario: path_circle_input_scaling_path_following}
      - {name: smooth_tv, scenario: path_circle_smooth_time_varying}
      - {name: pure_pursuit, scenario: path_circle_pure_pursuit}
      - {name: stanley, scenario: path_circle_stanley}
      - {name: rear_wheel, scenario: path_circle_rear_wheel_feedback}
      - {name: lqr, scenario: path_circle_lqr}
      - {name: mpc, scenario: path_circle_mpc}
  - name: park
    set: {duration: 30.0}
    success: {metric: final_error, threshold: 0.05}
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
