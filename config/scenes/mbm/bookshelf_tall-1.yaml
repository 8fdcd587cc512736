# MotionBenchMaker-like 'bookshelf_tall' instance 1 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.6042, 0.0972, 0.59]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-bookshelf_tall-1
task: mbm-bookshelf_tall
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6742, 0.0257, 0], size: [0.3, 0.7, 0.02]}
  - {id: 2, shape: box, xyz: [0.6742, 0.0257, 0.26], size: [0.3, 0.7, 0.02]}
  - {id: 3, shape: box, xyz: [0.6742, 0.0257, 0.52], size: [0.3, 0.7, 0.02]}
  - {id: 4, shape: box, xyz: [0.6742, 0.0257, 0.78], size: [0.3, 0.7, 0.02]}
  - {id: 5, shape: box, xyz: [0.6742, 0.0257, 1.04], size: [0.3, 0.7, 0.02]}
  - {id: 6, shape: box, xyz: [0.6742, -0.3343, 0.53], size: [0.3, 0.02, 1.06]}
  - {id: 7, shape: box, xyz: [0.6742, 0.3857, 0.53], size: [0.3, 0.02, 1.06]}
  - {id: 8, shape: box, xyz: [0.8342, 0.0257, 0.53], size: [0.02, 0.74, 1.06]}
  - {id: 9, shape: cylinder, xyz: [0.6042, 0.0972, 0.59], radius: 0.03, length: 0.12}
  - {id: 10, shape: cylinder, xyz: [0.6888, -0.2026, 0.5651], radius: 0.0281, length: 0.0702}
  - {id: 11, shape: cylinder, xyz: [0.6067, -0.0374, 0.562], radius: 0.0334, length: 0.0639}
goals:
  - {t: 0, xyz: [0.6042, 0.0972, 0.59], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [9]}
success: {pos_tol: 0.02, ori_tol: 0.1}
