# Seed paper Table I, tool test at 10 mm/s: 4-marker fixture along the 4 diagonals of the
# 50 x 50 x 30 mm volume (maximally misaligned with the plenoptic axes).
motion:
  path: paper
  speed_mm_s: 10
