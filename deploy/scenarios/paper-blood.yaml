# Seed paper Table I, "Blood occlusion": 1 mm/s, markers under artificial blood.
motion:
  path: paper
  speed_mm_s: 1
occlusion:
  kind: blood
