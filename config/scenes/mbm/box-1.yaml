# MotionBenchMaker-like 'box' instance 1 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.569, 0.0085, 0.09]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-box-1
task: mbm-box
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.5569, -0.0275, -0.01], size: [0.29, 0.29, 0.02]}
  - {id: 2, shape: box, xyz: [0.4194, -0.0275, 0.0661], size: [0.015, 0.29, 0.1321]}
  - {id: 3, shape: box, xyz: [0.5569, -0.165, 0.0661], size: [0.26, 0.015, 0.1321]}
  - {id: 4, shape: box, xyz: [0.6944, -0.0275, 0.0661], size: [0.015, 0.29, 0.1321]}
  - {id: 5, shape: box, xyz: [0.5569, 0.11, 0.0661], size: [0.26, 0.015, 0.1321]}
  - {id: 6, shape: cylinder, xyz: [0.569, 0.0085, 0.06], radius: 0.03, length: 0.12}
goals:
  - {t: 0, xyz: [0.569, 0.0085, 0.09], quat: [0, 0, 1, 0], approach: 0.1, allowed_contacts: [6]}
success: {pos_tol: 0.02, ori_tol: 0.1}
