# Calibration run (docs/calibration.md): the 11 x 10 checkerboard (5 mm squares) at a sequence of
# poses "x y z rx ry rz" (mm, degrees, world = robot base; the work centre is 500 0 200, the
# plenoptic camera looks down from 200 mm above it, the NIR camera from 257 mm, 13 degrees off).
# The first twelve poses are centred and turned 90 degrees so that the board fits the plenoptic
# camera's 70 x 52 mm field: both cameras see them (registration, plenoptic intrinsics and metric
# model; the board 204..213 mm from the plenoptic camera, tilted up to 18 degrees). The next seven
# are for the metric model's range ends, where the board no longer fits the plenoptic field whole
# and its pose comes from the NIR camera: two at the far end (213.5..215 mm; the tilted views reach
# it only with their edges), five near (186..198 mm). The rest spread the board over the NIR
# camera's wider field, tilted up to 40 degrees (NIR intrinsics and distortion). The first 19
# (registration and the metric model) are held 3 s, the others pose_period_s: the depth service
# averages the frames of a still board (depth.average_still, docs/calibration.md). NIR renders are
# noise-free (the intrinsics targets are stated for those); the plenoptic camera has
# its normal sensor noise.
nir:
  noise: false
  rate_hz: 5.0        # every NIR frame with a plenoptic frame of the same trigger; less load on a small host
plenoptic:
  noise: true          # a real camera's; the depth service averages the frames of a still board against it
board:
  enabled: true
  pose_period_s: 1.5
  speckle: 0.5         # printed speckle in the white squares for the plenoptic camera (texture for the metric model)
  poses:
    - "500 0 192 0 0 90 hold 3"
    - "500 0 187 16 0 90 hold 3"
    - "500 0 196 -16 0 90 hold 3"
    - "500 1 190 0 18 90 hold 3"
    - "500 -1 194 0 -18 90 hold 3"
    - "499 0 188 12 12 95 hold 3"
    - "501 0 195 -12 -12 85 hold 3"
    - "500 1 187 -12 14 92 hold 3"
    - "500 -1 196 12 -14 88 hold 3"
    - "500 0 190 18 6 90 hold 3"
    - "500 0 193 -18 -6 90 hold 3"
    - "500 0 189 8 -16 93 hold 3"
    - "500 0 185.5 0 0 90 hold 3"
    - "500 0 186.5 10 -8 90 hold 3"
    - "500 0 214 0 0 90 hold 3"
    - "500 0 211 6 5 90 hold 3"
    - "500 0 208 -6 -5 90 hold 3"
    - "500 0 205 8 -6 90 hold 3"
    - "500 0 202 -8 6 90 hold 3"
    - "512 -50 200 15 0 0"
    - "488 -50 200 -15 10 0"
    - "512 50 200 0 20 0"
    - "488 50 200 10 -20 0"
    - "500 -60 190 20 0 30"
    - "500 60 210 -20 0 -30"
    - "510 0 205 0 25 0"
    - "490 0 195 25 0 0"
    - "508 -30 200 -10 -15 45"
    - "492 30 200 10 15 -45"
    - "500 -25 185 -20 10 10"
    - "500 25 215 20 -10 -10"
    - "512 25 200 0 -20 60"
    - "488 -25 200 -25 0 -60"
    - "515 -62 200 20 15 0"
    - "485 62 200 -20 -15 0"
    - "515 62 205 -15 20 10"
    - "485 -62 195 15 -20 -10"
    - "514 -30 200 30 0 0"
    - "486 30 200 0 30 0"
    # Strong tilts across the NIR field: the principal point is the weakest intrinsic (with the
    # poses above alone its standard deviation was 1.4-1.5 px, and runs were 0.3-1.9 px off).
    - "500 0 200 40 0 0"
    - "500 0 200 -40 0 0"
    - "500 0 200 0 40 0"
    - "500 0 200 0 -40 0"
    - "510 -45 200 30 30 20"
    - "490 45 200 -30 -30 -20"
    - "490 -45 200 30 -30 -20"
    - "510 45 200 -30 30 20"
