# Calibration run: the 11 x 10 checkerboard (5 mm squares) seen by both cameras at a sequence of
# poses (x y z mm, rx ry rz degrees, world = robot base; the work centre is 500 0 200).
board:
  enabled: true
  pose_period_s: 1.0
  poses:
    - "500 0 200 0 0 0"
    - "495 6 205 12 0 5"
    - "505 -6 195 -12 4 -5"
    - "500 8 210 0 15 10"
    - "498 -8 190 0 -15 -10"
    - "503 3 200 10 10 0"
    - "497 -3 200 -10 -10 20"
    - "500 0 185 6 -8 -20"
    - "502 5 215 -6 8 30"
    - "499 -5 205 18 0 -30"
