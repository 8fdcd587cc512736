# MotionBenchMaker-like 'table_pick' instance 0 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.4921, -0.0579, 0.12]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-table_pick-0
task: mbm-table_pick
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6407, 0.0258, -0.02], size: [0.6, 1, 0.04]}
  - {id: 2, shape: cylinder, xyz: [0.4921, -0.0579, 0.075], radius: 0.03, length: 0.15}
  - {id: 3, shape: cylinder, xyz: [0.7135, -0.1377, 0.0491], radius: 0.0336, length: 0.0981}
  - {id: 4, shape: cylinder, xyz: [0.7023, 0.0829, 0.04], radius: 0.0347, length: 0.08}
  - {id: 5, shape: cylinder, xyz: [0.7241, 0.2815, 0.0424], radius: 0.0335, length: 0.0848}
  - {id: 6, shape: box, xyz: [0.7866, -0.0161, 0.0646], size: [0.0642, 0.0565, 0.1292]}
goals:
  - {t: 0, xyz: [0.4921, -0.0579, 0.12], quat: [0, 0, 1, 0], approach: 0.1, allowed_contacts: [2]}
success: {pos_tol: 0.02, ori_tol: 0.1}
