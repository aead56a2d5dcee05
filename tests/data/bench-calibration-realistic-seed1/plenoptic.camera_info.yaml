# ROS camera_info (written by nirtrack; version )
image_width: 1020
image_height: 767
camera_name: plenoptic
camera_matrix:
  rows: 3
  cols: 3
  data: [2931.88705234, 0, 509.5, 0, 2931.88705234, 383, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0, 0, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [2931.88705234, 0, 509.5, 0, 0, 2931.88705234, 383, 0, 0, 0, 1, 0]
