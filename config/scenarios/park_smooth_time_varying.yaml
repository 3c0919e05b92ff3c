name: park_smooth_time_varying
description: >-
  One parking task for all (issue 11): a pure 1 m sideways move, from (0, 1, 0, 0) to the origin
  with zero heading, under the chapter's smooth time-varying feedback (Sect. 4.1, Proposition 3,
  heat function eta2 (71) with the chapter's Figs. 20-26 gains), steering limited to 0.6 rad,
  wheelbase 1 m, 60 s. The time-varying stabiliser the Reeds-Shepp plan-then-track parking
  (park_reeds_shepp) is compared with.
vehicle:
  model: rear_drive
  wheelbase: 1.0
  substeps: 4
  profile: ideal
  actuators: {steering_angle_limit: 0.6}
initial_state: [0.0, 1.0, 0.0, 0.0]
duration: 60.0
control_period: 0.005
reference: {kind: goal, goal: [0.0, 0.0, 0.0]}
strategy:
  name: smooth_time_varying
  gains:
    task: point
    heat: eta2
    k1: 0.3333333333333333
    k2: 2.6666666666666665
    k_w2: 3.0
    k_u1: 10.0
    a: [40.0, 20.0, 20.0]
    beta: [1.0, 2.0, 3.0]
