# Seed paper Table II: 4 markers adhered to a deforming tissue patch, 1 mm/s along the paper path.
# Add occlusion.kind: blood or tissue for the other two rows.
scene:
  kind: tissue
  tissue_bulge_mm: 1.5
motion:
  path: paper
  speed_mm_s: 1
