image_width: 1280
image_height: 720
camera_name: cam6
camera_matrix:
  rows: 3
  cols: 3
  data: [848.70000000000005, 0, 642.20000000000005, 0, 847.89999999999998, 361.69999999999999, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.20499999999999999, 0.051999999999999998, -0.00040000000000000002, 0.00029999999999999997, -0.0060000000000000001]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [848.70000000000005, 0, 642.20000000000005, 0, 0, 847.89999999999998, 361.69999999999999, 0, 0, 0, 1, 0]
