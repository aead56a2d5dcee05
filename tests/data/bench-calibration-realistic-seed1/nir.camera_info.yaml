# ROS camera_info (written by nirtrack; version )
image_width: 2048
image_height: 1088
camera_name: nir
camera_matrix:
  rows: 3
  cols: 3
  data: [2909.02588323, 0, 1030.18364742, 0, 2909.05392176, 538.946664202, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.0800139056576, 0.019937010141, 7.81940155987e-05, 0.000226073038109, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [2909.02588323, 0, 1030.18364742, 0, 0, 2909.05392176, 538.946664202, 0, 0, 0, 1, 0]
