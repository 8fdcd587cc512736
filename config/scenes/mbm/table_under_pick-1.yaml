# MotionBenchMaker-like 'table_under_pick' instance 1 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.579, -0.0817, 0.06]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-table_under_pick-1
task: mbm-table_under_pick
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6378, -0.0441, -0.02], size: [0.7, 1, 0.04]}
  - {id: 2, shape: box, xyz: [0.6878, -0.0441, 0.3404], size: [0.5, 0.8, 0.03]}
  - {id: 3, shape: box, xyz: [0.4578, -0.4241, 0.1702], size: [0.03, 0.03, 0.3404]}
  - {id: 4, shape: box, xyz: [0.4578, 0.3359, 0.1702], size: [0.03, 0.03, 0.3404]}
  - {id: 5, shape: box, xyz: [0.9178, -0.4241, 0.1702], size: [0.03, 0.03, 0.3404]}
  - {id: 6, shape: box, xyz: [0.9178, 0.3359, 0.1702], size: [0.03, 0.03, 0.3404]}
  - {id: 7, shape: cylinder, xyz: [0.579, -0.0817, 0.06], radius: 0.03, length: 0.12}
  - {id: 8, shape: box, xyz: [0.7824, 0.1715, 0.0463], size: [0.0595, 0.052, 0.0925]}
  - {id: 9, shape: cylinder, xyz: [0.723, 0.0647, 0.032], radius: 0.0306, length: 0.0641}
goals:
  - {t: 0, xyz: [0.579, -0.0817, 0.06], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [7]}
success: {pos_tol: 0.02, ori_tol: 0.1}
