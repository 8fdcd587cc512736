# MotionBenchMaker-like 'bookshelf_small' instance 1 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.5949, -0.1644, 0.35]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-bookshelf_small-1
task: mbm-bookshelf_small
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6649, -0.0725, 0], size: [0.3, 0.7, 0.02]}
  - {id: 2, shape: box, xyz: [0.6649, -0.0725, 0.28], size: [0.3, 0.7, 0.02]}
  - {id: 3, shape: box, xyz: [0.6649, -0.0725, 0.56], size: [0.3, 0.7, 0.02]}
  - {id: 4, shape: box, xyz: [0.6649, -0.4325, 0.29], size: [0.3, 0.02, 0.58]}
  - {id: 5, shape: box, xyz: [0.6649, 0.2875, 0.29], size: [0.3, 0.02, 0.58]}
  - {id: 6, shape: box, xyz: [0.8249, -0.0725, 0.29], size: [0.02, 0.74, 0.58]}
  - {id: 7, shape: cylinder, xyz: [0.5949, -0.1644, 0.35], radius: 0.03, length: 0.12}
  - {id: 8, shape: cylinder, xyz: [0.7243, 0.0459, 0.3498], radius: 0.027, length: 0.1195}
  - {id: 9, shape: box, xyz: [0.6348, 0.2015, 0.3246], size: [0.0547, 0.0424, 0.0691]}
goals:
  - {t: 0, xyz: [0.5949, -0.1644, 0.35], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [7]}
success: {pos_tol: 0.02, ori_tol: 0.1}
