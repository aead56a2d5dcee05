%YAML:1.0
---
camera: plenoptic
width_px: 1020
height_px: 767
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.9318870523415985e+03, 0., 5.0950000000000000e+02, 0.,
       2.9318870523415985e+03, 383., 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
reprojection_rms_px: 9.2611935305641258e-01
view_count: 18
version: ""
stamp_ns: "1798158908580724266"
