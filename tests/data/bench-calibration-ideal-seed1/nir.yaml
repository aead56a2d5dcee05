%YAML:1.0
---
camera: nir
width_px: 2048
height_px: 1088
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.9096477108103891e+03, 0., 1.0267788014614705e+03, 0.,
       2.9096697410876450e+03, 5.4148615300058327e+02, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -7.9821863358325029e-02, 1.9269521014502779e-02,
       4.3979839809500768e-04, -2.6018218331839114e-04, 0. ]
reprojection_rms_px: 2.0209816574433763e-02
view_count: 33
version: ""
stamp_ns: "1798158908581092456"
