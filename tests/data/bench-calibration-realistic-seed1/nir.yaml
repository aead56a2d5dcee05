%YAML:1.0
---
camera: nir
width_px: 2048
height_px: 1088
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.9090258832295058e+03, 0., 1.0301836474155502e+03, 0.,
       2.9090539217576757e+03, 5.3894666420190742e+02, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.0013905657648793e-02, 1.9937010141029884e-02,
       7.8194015598708676e-05, 2.2607303810928160e-04, 0. ]
reprojection_rms_px: 2.7542970707830357e-02
view_count: 39
version: ""
stamp_ns: "1798160818489566686"
