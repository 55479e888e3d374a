image_width: 1280
image_height: 720
camera_name: cam1
camera_matrix:
  rows: 3
  cols: 3
  data: [1255, 0, 641.29999999999995, 0, 1253.2, 358.19999999999999, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.112, 0.085000000000000006, 0.00059999999999999995, -0.00040000000000000002, -0.01]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [1255, 0, 641.29999999999995, 0, 0, 1253.2, 358.19999999999999, 0, 0, 0, 1, 0]
