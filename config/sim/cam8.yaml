image_width: 1280
image_height: 720
camera_name: cam8
camera_matrix:
  rows: 3
  cols: 3
  data: [850.79999999999995, 0, 640.39999999999998, 0, 850.20000000000005, 363, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.20100000000000001, 0.049000000000000002, -0.00020000000000000001, -0.00050000000000000001, -0.0050000000000000001]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [850.79999999999995, 0, 640.39999999999998, 0, 0, 850.20000000000005, 363, 0, 0, 0, 1, 0]
