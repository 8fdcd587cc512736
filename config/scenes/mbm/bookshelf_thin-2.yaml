# MotionBenchMaker-like 'bookshelf_thin' instance 2 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.616, -0.0293, 0.33]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-bookshelf_thin-2
task: mbm-bookshelf_thin
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.616, -0.0751, 0], size: [0.16, 0.7, 0.02]}
  - {id: 2, shape: box, xyz: [0.616, -0.0751, 0.26], size: [0.16, 0.7, 0.02]}
  - {id: 3, shape: box, xyz: [0.616, -0.0751, 0.52], size: [0.16, 0.7, 0.02]}
  - {id: 4, shape: box, xyz: [0.616, -0.0751, 0.78], size: [0.16, 0.7, 0.02]}
  - {id: 5, shape: box, xyz: [0.616, -0.4351, 0.4], size: [0.16, 0.02, 0.8]}
  - {id: 6, shape: box, xyz: [0.616, 0.2849, 0.4], size: [0.16, 0.02, 0.8]}
  - {id: 7, shape: box, xyz: [0.706, -0.0751, 0.4], size: [0.02, 0.74, 0.8]}
  - {id: 8, shape: cylinder, xyz: [0.616, -0.0293, 0.33], radius: 0.03, length: 0.12}
  - {id: 9, shape: box, xyz: [0.625, -0.3635, 0.3286], size: [0.0624, 0.0677, 0.1172]}
  - {id: 10, shape: box, xyz: [0.6416, 0.1719, 0.303], size: [0.0534, 0.0443, 0.066]}
goals:
  - {t: 0, xyz: [0.616, -0.0293, 0.33], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [8]}
success: {pos_tol: 0.02, ori_tol: 0.1}
