image_width: 1280
image_height: 720
camera_name: cam4
camera_matrix:
  rows: 3
  cols: 3
  data: [1252.4000000000001, 0, 635.60000000000002, 0, 1250.8, 361.10000000000002, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.11799999999999999, 0.092999999999999999, -0.00050000000000000001, -0.00029999999999999997, -0.014999999999999999]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [1252.4000000000001, 0, 635.60000000000002, 0, 0, 1250.8, 361.10000000000002, 0, 0, 0, 1, 0]
