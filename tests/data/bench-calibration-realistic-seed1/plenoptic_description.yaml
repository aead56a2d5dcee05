# nirtrack plenoptic camera description (written by nirtrack-calibrate; keys = IDL PlenopticDescription)
camera: plenoptic
sensor_width_px: 1020
sensor_height_px: 767
pixel_size_mm: 0.022
mla_columns: 88
mla_rows: 76
micro_image_pitch_px: 11.655
micro_image_diameter_px: 11.2
mla_rotation_rad: 0.0015
mla_offset_x_px: 6.1975
mla_offset_y_px: 6.0375
odd_rows_shifted_right: true
lens_types:
  - {type_index: 0, focal_length_mm: 1.156, virtual_depth_min: 1.37075098814, virtual_depth_max: 3.65533596838}
  - {type_index: 1, focal_length_mm: 1.01, virtual_depth_min: 1.68333333333, virtual_depth_max: 4.48888888889}
  - {type_index: 2, focal_length_mm: 1.104, virtual_depth_min: 1.459030837, virtual_depth_max: 3.89074889868}
main_lens_focal_mm: 50
main_lens_to_mla_mm: 63.8515151515
mla_to_sensor_mm: 0.65
metric:
  kind: rational
  alpha: 4.51504508816
  beta: 232.212219119
  gamma: 0.0597392645339
  valid_z_min_mm: 185
  valid_z_max_mm: 215
  fit_rms_mm: 0.112196708183
virtual_width_px: 1020
virtual_height_px: 767
virtual_fx_px: 2931.88705234
virtual_fy_px: 2931.88705234
virtual_cx_px: 509.5
virtual_cy_px: 383
sensor_noise:
  dn_per_e: 0.08
  reference_gain: 10
  read_noise_e: 8
