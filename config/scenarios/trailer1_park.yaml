name: trailer1_park
description: >-
  Park the LAST TRAILER (issue 14): a car (l = 1 m) towing one on-axle trailer (d_1 = 1 m); the
  trailer's axle is to stop at the origin with zero heading. Chosen start: the 1 m sideways move of
  park_nonsmooth_time_varying for the trailer's axle, i.e. axle at (0, 1) heading 0, car and trailer
  in line (car's rear axle at (1, 1)), steering straight. Law: trailer_time_varying_parking, the
  nonsmooth time-varying stabiliser of Sect. 4.2, (85)-(88), on Sordalen's (2, 5) chained form in
  the goal's frame, gains retuned for n = 5: K = 3 m/s, omega = pi/3 rad/s (T = 6 s, ten periods),
  kappa = 8, lambda_2..5 = 6. The first period swings the trailer up to 8 m back along the goal axis
  (reversing, the hitch angle stays below 0.41 rad), then the swings shrink geometrically. Ideal
  vehicle (no steering limit: the steering reaches 0.66 rad), 60 s.
vehicle: {model: rear_drive, wheelbase: 1.0, trailers: [1.0], substeps: 4, profile: ideal}
initial_state: [1.0, 1.0, 0.0, 0.0, 0.0]
duration: 60.0
control_period: 0.01
reference: {kind: goal, goal: [0.0, 0.0, 0.0]}
strategy:
  name: trailer_time_varying_parking
  gains: {K: 3.0, omega: 1.0471975511965976, kappa: 8.0, lambdas: [6.0, 6.0, 6.0, 6.0], hitch_limit: 1.2,
          chained_margin: 0.05}
