# MotionBenchMaker-like 'bookshelf_small' instance 2 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.6246, 0.153, 0.35]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-bookshelf_small-2
task: mbm-bookshelf_small
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6946, 0.0387, 0], size: [0.3, 0.7, 0.02]}
  - {id: 2, shape: box, xyz: [0.6946, 0.0387, 0.28], size: [0.3, 0.7, 0.02]}
  - {id: 3, shape: box, xyz: [0.6946, 0.0387, 0.56], size: [0.3, 0.7, 0.02]}
  - {id: 4, shape: box, xyz: [0.6946, -0.3213, 0.29], size: [0.3, 0.02, 0.58]}
  - {id: 5, shape: box, xyz: [0.6946, 0.3987, 0.29], size: [0.3, 0.02, 0.58]}
  - {id: 6, shape: box, xyz: [0.8546, 0.0387, 0.29], size: [0.02, 0.74, 0.58]}
  - {id: 7, shape: cylinder, xyz: [0.6246, 0.153, 0.35], radius: 0.03, length: 0.12}
  - {id: 8, shape: cylinder, xyz: [0.7623, -0.246, 0.3502], radius: 0.021, length: 0.1204}
  - {id: 9, shape: cylinder, xyz: [0.6471, 0.0279, 0.3217], radius: 0.0244, length: 0.0635}
goals:
  - {t: 0, xyz: [0.6246, 0.153, 0.35], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [7]}
success: {pos_tol: 0.02, ori_tol: 0.1}
