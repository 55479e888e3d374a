# stereo.yaml for opencv-doc's aloe pair (Middlebury 2006 "Aloe", full size 1282x1110, already
# rectified). Nominal calibration: Middlebury 2006 gives f = 3740 px and a 160 mm baseline at full
# size; the principal point is taken at the image centre and the disparity offset as 0, so depths
# are approximate. Disparities (aloeGT.png, 43..211 px at full size) do not depend on it.
left:
  image_width: 1282
  image_height: 1110
  camera_name: aloe_left
  camera_matrix: {rows: 3, cols: 3, data: [3740, 0, 640.5, 0, 3740, 554.5, 0, 0, 1]}
  distortion_model: plumb_bob
  distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}
  rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}
  projection_matrix: {rows: 3, cols: 4, data: [3740, 0, 640.5, 0, 0, 3740, 554.5, 0, 0, 0, 1, 0]}
right:
  image_width: 1282
  image_height: 1110
  camera_name: aloe_right
  camera_matrix: {rows: 3, cols: 3, data: [3740, 0, 640.5, 0, 3740, 554.5, 0, 0, 1]}
  distortion_model: plumb_bob
  distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}
  rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}
  projection_matrix: {rows: 3, cols: 4, data: [3740, 0, 640.5, -598.4, 0, 3740, 554.5, 0, 0, 0, 1, 0]}
