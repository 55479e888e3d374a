# The six numbered orange reference points of the default simulated lab (mcl::sim::LabParams::
# default_lab), map coordinates in metres: point 1 is the origin, x towards point 2, z up. In a
# real lab, measure them (or their distance matrix, see docs/lab-setup.md) and write your own file.
# The floor checkerboard and the four tag36h11 tags of the same lab follow: extrinsic_calibrator's
# method "all" uses them together with the points (test_sim_extrinsics checks them against the
# simulator's truth).
points:
  - {id: 1, x: 0.0, y: 0.0, z: 0.0}
  - {id: 2, x: 1.6, y: 0.0, z: 0.0}
  - {id: 3, x: 1.75, y: 0.8, z: 0.0}
  - {id: 4, x: 1.3, y: 1.4, z: 0.0}
  - {id: 5, x: 0.25, y: 1.35, z: 0.0}
  - {id: 6, x: -0.15, y: 0.7, z: 0.0}
# 9x6 inner corners, 10 cm squares; corner 0 is 0.4 m along 1->2 and 0.4 m across from point 1.
board: {cols: 9, rows: 6, square_size_m: 0.10, first_corner_offset_m: [0.4, 0.4]}
# Tag frame = libapriltag's (x right, y down in the bitmap, z into the tag): a tag lying face up on
# the floor with yaw Y has rpy [pi, 0, Y]. size_m = the black square's edge.
tags:
  - {id: 0, size_m: 0.16, position: [0.8, 0.03, 0.0], rpy: [3.141592653589793, 0.0, 0.0]}
  - {id: 1, size_m: 0.16, position: [0.8, 1.27, 0.0], rpy: [3.141592653589793, 0.0, 0.0]}
  - {id: 2, size_m: 0.16, position: [2.0, 0.35, 0.0], rpy: [3.141592653589793, 0.0, 1.5707963267948966]}
  - {id: 3, size_m: 0.16, position: [-0.4, 1.0, 0.0], rpy: [3.141592653589793, 0.0, -1.5707963267948966]}
