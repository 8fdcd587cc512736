# Calibration pour 1 (sai-train calibrate): upright 0.3 s, tilt to 110 deg over 3 s, hold to 8 s.
points: [[0, 0], [0.3, 0], [3.3, 110]]
duration_s: 8
