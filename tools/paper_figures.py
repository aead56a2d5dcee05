"""The seed paper's published figures (Tables I and II, NIR-3D and its optical tracker), which
tools/results_tables.py and tools/results_seeds.py set our figures beside."""

# Seed paper, Table I: Polaris norm, NIR-3D norm, X, Y, Z, spatial -- RMSE (CI), mm.
PAPER_T1 = {
    "static": ((0.29, 0.24), (1.42, 1.09), (0.50, 0.38), (0.50, 0.36), (1.23, 0.96), (0.87, 0.89)),
    "1mm": ((0.18, 0.14), (1.61, 1.27), (0.49, 0.37), (0.51, 0.39), (1.45, 1.15), (0.78, 0.80)),
    "5mm": ((0.39, 0.33), (5.82, 4.94), (1.82, 1.34), (1.76, 1.19), (5.24, 4.60), (2.61, 2.71)),
    "10mm": ((0.69, 0.61), (11.94, 11.00), (4.13, 3.38), (5.66, 5.01), (9.67, 9.19), (5.69, 6.01)),
    "blood": (None, (1.62, 1.28), (0.49, 0.38), (0.51, 0.39), (1.46, 1.15), (0.79, 0.81)),
    "tissue": (None, (1.71, 1.36), (0.49, 0.39), (0.50, 0.38), (1.56, 1.24), (0.89, 0.91)),
}
T1_NAMES = {"static": "Static test", "1mm": "1 mm/s", "5mm": "5 mm/s", "10mm": "10 mm/s",
            "blood": "Blood occlusion (1 mm/s)", "tissue": "Tissue occlusion (1 mm/s)"}
# Table II: NIR-3D norm, X, Y, Z, spatial; then the single-marker error row.
PAPER_T2 = {
    "patch": (((1.83, 1.49), (0.57, 0.44), (0.59, 0.46), (1.64, 1.35), (0.93, 0.95)), (1.62, 1.65)),
    "patch-blood": (((1.85, 1.52), (0.58, 0.45), (0.57, 0.45), (1.67, 1.38), (0.95, 0.97)), (1.59, 1.62)),
    "patch-tissue": (None, None),  # the paper's third row did not survive in our copy of the text
}
T2_NAMES = {"patch": "Unoccluded", "patch-blood": "Blood occlusion", "patch-tissue": "Tissue occlusion"}
