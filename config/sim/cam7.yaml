image_width: 1280
image_height: 720
camera_name: cam7
camera_matrix:
  rows: 3
  cols: 3
  data: [855.10000000000002, 0, 636.89999999999998, 0, 853.60000000000002, 357.60000000000002, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.192, 0.041000000000000002, 0.00050000000000000001, 0.0001, -0.0030000000000000001]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [855.10000000000002, 0, 636.89999999999998, 0, 0, 853.60000000000002, 357.60000000000002, 0, 0, 0, 1, 0]
