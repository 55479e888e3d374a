# The lab's two-wheeled robot (seed 001, section 5). Loaded by wheel_odometry and sim_lab.
ticks_per_rev: 22016          # 512-pulse encoder x 43:1 gear
wheel_radius_m: 0.035
axle_length_m: 0.235
invert_left: false
invert_right: true            # the right encoder counts backwards when driving forward
marker_height_m: 1.65         # base_link -> marker (the coloured head), z up
marker_radius_m: 0.06         # the head is a sphere: the triangulator corrects its image centroid (0 = flat marker)
# Wheel error. wheel_odometry's covariance takes all of it as random slip (slip_variance_m2_per_m).
# The localizer splits it: each wheel's scale error (travelled / measured - 1; a worn tyre, a load),
# estimated as a state from this prior and random walk, and the random slip left beside it.
slip_variance_m2_per_m: 1.0e-5              # (3.2 mm)^2 per metre per wheel
wheel_scale_std: 0.005                      # prior sd of each wheel's scale error
wheel_scale_random_walk_per_sqrt_m: 0.002   # how fast a scale changes with the path (per sqrt(m))
random_slip_variance_m2_per_m: 1.0e-6       # the slip the scales do not explain
