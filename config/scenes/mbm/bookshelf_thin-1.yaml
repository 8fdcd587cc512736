# MotionBenchMaker-like 'bookshelf_thin' instance 1 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.6249, 0.1693, 0.33]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-bookshelf_thin-1
task: mbm-bookshelf_thin
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6249, 0.0482, 0], size: [0.16, 0.7, 0.02]}
  - {id: 2, shape: box, xyz: [0.6249, 0.0482, 0.26], size: [0.16, 0.7, 0.02]}
  - {id: 3, shape: box, xyz: [0.6249, 0.0482, 0.52], size: [0.16, 0.7, 0.02]}
  - {id: 4, shape: box, xyz: [0.6249, 0.0482, 0.78], size: [0.16, 0.7, 0.02]}
  - {id: 5, shape: box, xyz: [0.6249, -0.3118, 0.4], size: [0.16, 0.02, 0.8]}
  - {id: 6, shape: box, xyz: [0.6249, 0.4082, 0.4], size: [0.16, 0.02, 0.8]}
  - {id: 7, shape: box, xyz: [0.7149, 0.0482, 0.4], size: [0.02, 0.74, 0.8]}
  - {id: 8, shape: cylinder, xyz: [0.6249, 0.1693, 0.33], radius: 0.03, length: 0.12}
  - {id: 9, shape: cylinder, xyz: [0.6629, -0.1425, 0.3137], radius: 0.0265, length: 0.0874}
  - {id: 10, shape: box, xyz: [0.6468, -0.0134, 0.3302], size: [0.0527, 0.0592, 0.1204]}
goals:
  - {t: 0, xyz: [0.6249, 0.1693, 0.33], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [8]}
success: {pos_tol: 0.02, ori_tol: 0.1}
