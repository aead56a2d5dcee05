# ROS camera_info (written by nirtrack; version )
image_width: 2048
image_height: 1088
camera_name: nir
camera_matrix:
  rows: 3
  cols: 3
  data: [2909.64771081, 0, 1026.77880146, 0, 2909.66974109, 541.486153001, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.0798218633583, 0.0192695210145, 0.000439798398095, -0.000260182183318, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [2909.64771081, 0, 1026.77880146, 0, 0, 2909.66974109, 541.486153001, 0, 0, 0, 1, 0]
