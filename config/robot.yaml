# The lab's two-wheeled robot (seed 001, section 5). Loaded by wheel_odometry and sim_lab.
ticks_per_rev: 22016          # 512-pulse encoder x 43:1 gear
wheel_radius_m: 0.035
axle_length_m: 0.235
invert_left: false
invert_right: true            # the right encoder counts backwards when driving forward
marker_height_m: 1.65         # base_link -> marker (the coloured head), z up
marker_radius_m: 0.06         # the head is a sphere: the triangulator corrects its image centroid (0 = flat marker)
