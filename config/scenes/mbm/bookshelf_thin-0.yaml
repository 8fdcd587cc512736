# MotionBenchMaker-like 'bookshelf_thin' instance 0 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.5804, -0.1627, 0.33]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-bookshelf_thin-0
task: mbm-bookshelf_thin
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.5804, -0.066, 0], size: [0.16, 0.7, 0.02]}
  - {id: 2, shape: box, xyz: [0.5804, -0.066, 0.26], size: [0.16, 0.7, 0.02]}
  - {id: 3, shape: box, xyz: [0.5804, -0.066, 0.52], size: [0.16, 0.7, 0.02]}
  - {id: 4, shape: box, xyz: [0.5804, -0.066, 0.78], size: [0.16, 0.7, 0.02]}
  - {id: 5, shape: box, xyz: [0.5804, -0.426, 0.4], size: [0.16, 0.02, 0.8]}
  - {id: 6, shape: box, xyz: [0.5804, 0.294, 0.4], size: [0.16, 0.02, 0.8]}
  - {id: 7, shape: box, xyz: [0.6704, -0.066, 0.4], size: [0.02, 0.74, 0.8]}
  - {id: 8, shape: cylinder, xyz: [0.5804, -0.1627, 0.33], radius: 0.03, length: 0.12}
  - {id: 9, shape: cylinder, xyz: [0.5996, -0.3339, 0.3394], radius: 0.03, length: 0.1389}
  - {id: 10, shape: cylinder, xyz: [0.5619, 0.0733, 0.3173], radius: 0.0347, length: 0.0946}
goals:
  - {t: 0, xyz: [0.5804, -0.1627, 0.33], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [8]}
success: {pos_tol: 0.02, ori_tol: 0.1}
