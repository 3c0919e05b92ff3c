# Strategy nonsmooth_time_varying: the chapter's default gains (car_control.strategies.nonsmooth_time_varying).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/nonsmooth_time_varying.yaml
controller:
  ros__parameters:
    strategy: nonsmooth_time_varying
    nonsmooth_time_varying.K: 2.0  # saturation K of k(X) (88), m/s; finite, > 0
    nonsmooth_time_varying.omega: 1.0  # angular frequency w of f = (1 - cos w t)/2 (78), rad/s; T = 2 pi/w; finite, > 0
    nonsmooth_time_varying.kappa: 3.0  # kappa of G(X2) (88); finite, > 0
    nonsmooth_time_varying.lambdas: [1.0, 1.0, 1.0]  # lambda2, lambda3, lambda4 of (82)/(84); a list of 3 numbers, each finite, > 0
    nonsmooth_time_varying.cos_margin: 0.05  # smallest |cos theta| in the goal frame used by (8)-(9) (guard); in (0, 0.5]
