image_width: 1280
image_height: 720
camera_name: cam3
camera_matrix:
  rows: 3
  cols: 3
  data: [1261.9000000000001, 0, 643, 0, 1259.7, 356.89999999999998, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.105, 0.070999999999999994, 0.00040000000000000002, 0.00020000000000000001, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [1261.9000000000001, 0, 643, 0, 0, 1259.7, 356.89999999999998, 0, 0, 0, 1, 0]
