# Sphere set of panda arm 'arm' (45 spheres), generated from
# panda.urdf's collision geometry by (from the repository root):
#   python3 scripts/gen-spheres.py config/robots/urdf/panda.urdf config/robots/panda-spheres.yaml
# Do not edit by hand: change the robot YAML, regenerate the URDF, rerun this (docs/robots.md).
robot: panda
arm: arm
generator: {spacing: 0.75, box_cell: 1.0}
spheres:
  - {source: link1, link: 1, center: [0, 0, -0.160833], radius: 0.095577}
  - {source: link1, link: 1, center: [0, 0, -0.0965], radius: 0.095577}
  - {source: link1, link: 1, center: [0, 0, -0.032167], radius: 0.095577}
  - {source: link1_p0, link: 1, center: [0, 0, -0.193], radius: 0.090001}
  - {source: link1_p1, link: 1, center: [0, 0, 0], radius: 0.090001}
  - {source: upper_arm, link: 3, center: [0, 0, -0.289667], radius: 0.084224}
  - {source: upper_arm, link: 3, center: [0, 0, -0.237], radius: 0.084224}
  - {source: upper_arm, link: 3, center: [0, 0, -0.184333], radius: 0.084224}
  - {source: upper_arm, link: 3, center: [0, 0, -0.131667], radius: 0.084224}
  - {source: upper_arm, link: 3, center: [0, 0, -0.079], radius: 0.084224}
  - {source: upper_arm, link: 3, center: [0, 0, -0.026333], radius: 0.084224}
  - {source: upper_arm_p0, link: 3, center: [0, 0, -0.316], radius: 0.080001}
  - {source: upper_arm_p1, link: 3, center: [0, 0, 0], radius: 0.080001}
  - {source: elbow, link: 4, center: [-0.01375, 0.016667, 0], radius: 0.078052}
  - {source: elbow, link: 4, center: [-0.04125, 0.05, 0], radius: 0.078052}
  - {source: elbow, link: 4, center: [-0.06875, 0.083333, 0], radius: 0.078052}
  - {source: elbow_p0, link: 4, center: [0, 0, 0], radius: 0.075001}
  - {source: elbow_p1, link: 4, center: [-0.0825, 0.1, 0], radius: 0.075001}
  - {source: forearm, link: 5, center: [0, 0, -0.260333], radius: 0.073894}
  - {source: forearm, link: 5, center: [0, 0, -0.213], radius: 0.073894}
  - {source: forearm, link: 5, center: [0, 0, -0.165667], radius: 0.073894}
  - {source: forearm, link: 5, center: [0, 0, -0.118333], radius: 0.073894}
  - {source: forearm, link: 5, center: [0, 0, -0.071], radius: 0.073894}
  - {source: forearm, link: 5, center: [0, 0, -0.023667], radius: 0.073894}
  - {source: forearm_p0, link: 5, center: [0, 0, -0.284], radius: 0.070002}
  - {source: forearm_p1, link: 5, center: [0, 0, 0], radius: 0.070002}
  - {source: wrist, link: 7, center: [0, 0, -0.089167], radius: 0.072237}
  - {source: wrist, link: 7, center: [0, 0, -0.0535], radius: 0.072237}
  - {source: wrist, link: 7, center: [0, 0, -0.017833], radius: 0.072237}
  - {source: wrist_p0, link: 7, center: [0, 0, -0.107], radius: 0.070002}
  - {source: wrist_p1, link: 7, center: [0, 0, 0], radius: 0.070002}
  - {source: palm, link: 7, center: [-0.065584, -0.042603, 0.0292], radius: 0.042037}
  - {source: palm, link: 7, center: [-0.029522, -0.006541, 0.0292], radius: 0.042037}
  - {source: palm, link: 7, center: [0.006541, 0.029522, 0.0292], radius: 0.042037}
  - {source: palm, link: 7, center: [0.042603, 0.065584, 0.0292], radius: 0.042037}
  - {source: palm, link: 7, center: [-0.042603, -0.065584, 0.0292], radius: 0.042037}
  - {source: palm, link: 7, center: [-0.006541, -0.029522, 0.0292], radius: 0.042037}
  - {source: palm, link: 7, center: [0.029522, 0.006541, 0.0292], radius: 0.042037}
  - {source: palm, link: 7, center: [0.065584, 0.042603, 0.0292], radius: 0.042037}
  - {source: left_finger, link: 7, center: [0.035355, 0.035355, 0.0674], radius: 0.016765}
  - {source: left_finger, link: 7, center: [0.035355, 0.035355, 0.0854], radius: 0.016765}
  - {source: left_finger, link: 7, center: [0.035355, 0.035355, 0.1034], radius: 0.016765}
  - {source: right_finger, link: 7, center: [-0.035355, -0.035355, 0.0674], radius: 0.016765}
  - {source: right_finger, link: 7, center: [-0.035355, -0.035355, 0.0854], radius: 0.016765}
  - {source: right_finger, link: 7, center: [-0.035355, -0.035355, 0.1034], radius: 0.016765}
