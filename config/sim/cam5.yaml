image_width: 1280
image_height: 720
camera_name: cam5
camera_matrix:
  rows: 3
  cols: 3
  data: [852.29999999999995, 0, 639.5, 0, 851.10000000000002, 359.80000000000001, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.19800000000000001, 0.045999999999999999, 0.00020000000000000001, -0.00059999999999999995, -0.0040000000000000001]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [852.29999999999995, 0, 639.5, 0, 0, 851.10000000000002, 359.80000000000001, 0, 0, 0, 1, 0]
