# Scaling test: 64 markers, 6 mm apart, on the fixture, moving at 5 mm/s.
scene:
  marker_count: 64
  marker_spacing_mm: 6
motion:
  path: paper
  speed_mm_s: 5
