# Seed paper Table I, "Tissue occlusion": 1 mm/s, a 1.3 mm layer of porcine bowel over the markers.
motion:
  path: paper
  speed_mm_s: 1
occlusion:
  kind: tissue
