image_width: 1280
image_height: 720
camera_name: cam2
camera_matrix:
  rows: 3
  cols: 3
  data: [1249.5999999999999, 0, 637.79999999999995, 0, 1251, 362.39999999999998, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.124, 0.10199999999999999, -0.00029999999999999997, 0.00050000000000000001, -0.02]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [1249.5999999999999, 0, 637.79999999999995, 0, 0, 1251, 362.39999999999998, 0, 0, 0, 1, 0]
