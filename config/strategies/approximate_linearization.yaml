# Strategy approximate_linearization: the chapter's default gains (car_control.strategies.approximate_linearization).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/approximate_linearization.yaml
controller:
  ros__parameters:
    strategy: approximate_linearization
    approximate_linearization.lambda1: 5.0  # eigenvalue -lambda1 of the x1 error (k1 = lambda1), 1/s; finite, > 0
    approximate_linearization.lambda2: 5.0  # real eigenvalue -lambda2 of the (x2, x3, x4) error, 1/s; finite, > 0
    approximate_linearization.omega_n: 5.0  # modulus of the complex eigenvalue pair, rad/s; finite, > 0
    approximate_linearization.zeta: 1.0  # damping of the complex eigenvalue pair (chapter: 0 < zeta <= 1); finite, > 0
    approximate_linearization.variant: "eigenvalue"  # eigenvalue: (29) with constant eigenvalues; input_scaled: (30), three eigenvalues at -alpha |u_d1|; one of eigenvalue, input_scaled
    approximate_linearization.alpha: 5.0  # input-scaled variant (30): eigenvalues at -alpha |u_d1|, 1/m; finite, > 0
    approximate_linearization.min_reference_speed: 0.001  # floor of |u_d1| in the 1/u_d1 terms of (29), m/s; finite, > 0
    approximate_linearization.chained_margin: 0.05  # smallest |cos(theta)| used in the chained transform (8)-(9); in (0, 1]
