# MotionBenchMaker-like 'bookshelf_small' instance 0 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.5946, -0.0273, 0.35]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-bookshelf_small-0
task: mbm-bookshelf_small
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6646, -0.0164, 0], size: [0.3, 0.7, 0.02]}
  - {id: 2, shape: box, xyz: [0.6646, -0.0164, 0.28], size: [0.3, 0.7, 0.02]}
  - {id: 3, shape: box, xyz: [0.6646, -0.0164, 0.56], size: [0.3, 0.7, 0.02]}
  - {id: 4, shape: box, xyz: [0.6646, -0.3764, 0.29], size: [0.3, 0.02, 0.58]}
  - {id: 5, shape: box, xyz: [0.6646, 0.3436, 0.29], size: [0.3, 0.02, 0.58]}
  - {id: 6, shape: box, xyz: [0.8246, -0.0164, 0.29], size: [0.02, 0.74, 0.58]}
  - {id: 7, shape: cylinder, xyz: [0.5946, -0.0273, 0.35], radius: 0.03, length: 0.12}
  - {id: 8, shape: box, xyz: [0.7627, -0.012, 0.3463], size: [0.06, 0.0509, 0.1126]}
  - {id: 9, shape: cylinder, xyz: [0.7507, -0.1911, 0.3354], radius: 0.0267, length: 0.0909}
goals:
  - {t: 0, xyz: [0.5946, -0.0273, 0.35], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [7]}
success: {pos_tol: 0.02, ori_tol: 0.1}
