name: park_reeds_shepp
description: >-
  Plan, then track, for parking (issue 11 items 3-4): a pure 1 m sideways move from (0, 1, 0, 0) to
  the origin with zero heading, steering limited to 0.6 rad. The planner turns the goal into the
  shortest Reeds-Shepp path (OMPL, turning radius l / tan(0.6 - 0.1) = 1.8305 m for l = 1 m: the
  steering limit less a 0.1 rad margin for the feedback, without which the follower saturates on the
  arcs and ends 5 cm, 0.13 rad off; forward, back, forward, two cusps) and the chapter's input-scaling path follower (58)-(59) tracks it
  forwards and backwards, segment by segment, slowing to rest at the path's end
  (input_scaling_path_parking); the baseline the time-varying stabilisers are
  compared with on parking (park_smooth_time_varying, park_nonsmooth_time_varying).
vehicle:
  model: rear_drive
  wheelbase: 1.0
  substeps: 4
  profile: ideal
  actuators: {steering_angle_limit: 0.6}
initial_state: [0.0, 1.0, 0.0, 0.0]
duration: 60.0
control_period: 0.001
reference:
  kind: path
  curve: reeds_shepp
  params: {start_x: 0.0, start_y: 1.0, start_theta: 0.0, goal_x: 0.0, goal_y: 0.0, goal_theta: 0.0,
           turning_radius: 1.830487721712452, spacing: 0.01}
strategy:
  name: input_scaling_path_parking
  # alpha = 8 per metre of path (k1 = alpha^3, k2 = 3 alpha^2, k3 = 3 alpha): the segments are
  # 0.68-1.88 m long, so the chapter's alpha = 1 leaves the transient at each cusp unfinished.
  gains: {path_speed: 0.5, k1: 512.0, k2: 192.0, k3: 24.0, slow_distance: 0.5, min_speed_fraction: 0.1}
