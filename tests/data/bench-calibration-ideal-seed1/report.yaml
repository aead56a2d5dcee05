# nirtrack calibration version
version: 20261225T003540Z
created_utc: 2026-12-25T00:35:40Z
workflow: "robot (reprojection)"
quality:
  world_T_nir.poses: "120"
  world_T_nir.reprojection_rms_px: "0.3319"
  world_T_nir.residual_rms_mm: "0.04556"
  world_T_nir.umeyama_rms_mm: "0.04453"
