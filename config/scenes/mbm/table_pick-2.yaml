# MotionBenchMaker-like 'table_pick' instance 2 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.4557, -0.0996, 0.12]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-table_pick-2
task: mbm-table_pick
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6474, 0.0448, -0.02], size: [0.6, 1, 0.04]}
  - {id: 2, shape: cylinder, xyz: [0.4557, -0.0996, 0.075], radius: 0.03, length: 0.15}
  - {id: 3, shape: box, xyz: [0.7342, 0.1652, 0.0568], size: [0.0582, 0.0582, 0.1136]}
  - {id: 4, shape: box, xyz: [0.6325, -0.2391, 0.0472], size: [0.0617, 0.0698, 0.0945]}
  - {id: 5, shape: box, xyz: [0.7798, 0.0309, 0.0478], size: [0.0411, 0.0408, 0.0956]}
  - {id: 6, shape: cylinder, xyz: [0.586, -0.1271, 0.0452], radius: 0.0279, length: 0.0904}
goals:
  - {t: 0, xyz: [0.4557, -0.0996, 0.12], quat: [0, 0, 1, 0], approach: 0.1, allowed_contacts: [2]}
success: {pos_tol: 0.02, ori_tol: 0.1}
