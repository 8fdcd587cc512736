# MotionBenchMaker-like 'table_under_pick' instance 0 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.5382, -0.0064, 0.06]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-table_under_pick-0
task: mbm-table_under_pick
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6366, 0.017, -0.02], size: [0.7, 1, 0.04]}
  - {id: 2, shape: box, xyz: [0.6866, 0.017, 0.314], size: [0.5, 0.8, 0.03]}
  - {id: 3, shape: box, xyz: [0.4566, -0.363, 0.157], size: [0.03, 0.03, 0.314]}
  - {id: 4, shape: box, xyz: [0.4566, 0.397, 0.157], size: [0.03, 0.03, 0.314]}
  - {id: 5, shape: box, xyz: [0.9166, -0.363, 0.157], size: [0.03, 0.03, 0.314]}
  - {id: 6, shape: box, xyz: [0.9166, 0.397, 0.157], size: [0.03, 0.03, 0.314]}
  - {id: 7, shape: cylinder, xyz: [0.5382, -0.0064, 0.06], radius: 0.03, length: 0.12}
  - {id: 8, shape: cylinder, xyz: [0.7162, 0.287, 0.0352], radius: 0.0255, length: 0.0704}
  - {id: 9, shape: box, xyz: [0.708, -0.1782, 0.0566], size: [0.0537, 0.0412, 0.1133]}
goals:
  - {t: 0, xyz: [0.5382, -0.0064, 0.06], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [7]}
success: {pos_tol: 0.02, ori_tol: 0.1}
