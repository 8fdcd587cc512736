# Calibration pour 2 (sai-train calibrate): a slower, shallower pour that stops and tilts back:
# 0 -> 80 deg over 4 s, held 2 s, back upright by 7 s, observed to 8 s (onset, stop, film).
points: [[0, 0], [0.3, 0], [4.3, 80], [6.3, 80], [7.0, 0]]
duration_s: 8
