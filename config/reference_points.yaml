# The numbered reference points of your lab for the extrinsic calibrator (lab.launch). Mark 6 or
# more orange discs on the floor where at least two cameras see each, number them, and measure every
# pairwise distance with a laser distance meter (metres). The calibrator reconstructs the points by
# multidimensional scaling: point 1 is the map origin, +x points towards point 2, point 3 lies on
# the +y side, z up (REP-103). The fit residual is reported; redo a measurement whose row stands out.
# Alternatively give coordinates directly: points: [{id: 1, x: 0.0, y: 0.0, z: 0.0}, ...]
# (the values below are the simulated lab's points, config/sim/reference_points.yaml, to the mm).
distances:
  - [0.000, 1.600, 1.924, 1.910, 1.373, 0.716]
  - [1.600, 0.000, 0.814, 1.432, 1.909, 1.885]
  - [1.924, 0.814, 0.000, 0.750, 1.598, 1.903]
  - [1.910, 1.432, 0.750, 0.000, 1.051, 1.610]
  - [1.373, 1.909, 1.598, 1.051, 0.000, 0.763]
  - [0.716, 1.885, 1.903, 1.610, 0.763, 0.000]
# heights: [0, 0, 0, 0, 0, 0]   # optional, metres above the floor, one per point
