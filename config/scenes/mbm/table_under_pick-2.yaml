# MotionBenchMaker-like 'table_under_pick' instance 2 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.5204, -0.0032, 0.06]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-table_under_pick-2
task: mbm-table_under_pick
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6213, -0.0079, -0.02], size: [0.7, 1, 0.04]}
  - {id: 2, shape: box, xyz: [0.6713, -0.0079, 0.3188], size: [0.5, 0.8, 0.03]}
  - {id: 3, shape: box, xyz: [0.4413, -0.3879, 0.1594], size: [0.03, 0.03, 0.3188]}
  - {id: 4, shape: box, xyz: [0.4413, 0.3721, 0.1594], size: [0.03, 0.03, 0.3188]}
  - {id: 5, shape: box, xyz: [0.9013, -0.3879, 0.1594], size: [0.03, 0.03, 0.3188]}
  - {id: 6, shape: box, xyz: [0.9013, 0.3721, 0.1594], size: [0.03, 0.03, 0.3188]}
  - {id: 7, shape: cylinder, xyz: [0.5204, -0.0032, 0.06], radius: 0.03, length: 0.12}
  - {id: 8, shape: box, xyz: [0.7327, 0.0727, 0.0583], size: [0.0414, 0.0468, 0.1166]}
  - {id: 9, shape: cylinder, xyz: [0.7619, -0.0473, 0.0526], radius: 0.0314, length: 0.1052}
goals:
  - {t: 0, xyz: [0.5204, -0.0032, 0.06], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [7]}
success: {pos_tol: 0.02, ori_tol: 0.1}
