# nirtrack calibration version
version: 20261225T010729Z
created_utc: 2026-12-25T01:07:29Z
workflow: "robot (reprojection)"
quality:
  flange_T_fixture.rotation_deg: "14.21"
  flange_T_fixture.translation_mm: "15.29 4.132 54.13"
  hand_eye.rotation_span_deg: "49.51"
  world_T_nir.poses: "120"
  world_T_nir.residual_rms_mm: "1.08"
