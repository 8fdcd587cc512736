# MotionBenchMaker-like 'box' instance 0 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.5673, 0.1127, 0.09]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-box-0
task: mbm-box
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.5459, 0.0894, -0.01], size: [0.29, 0.29, 0.02]}
  - {id: 2, shape: box, xyz: [0.4084, 0.0894, 0.0745], size: [0.015, 0.29, 0.149]}
  - {id: 3, shape: box, xyz: [0.5459, -0.0481, 0.0745], size: [0.26, 0.015, 0.149]}
  - {id: 4, shape: box, xyz: [0.6834, 0.0894, 0.0745], size: [0.015, 0.29, 0.149]}
  - {id: 5, shape: box, xyz: [0.5459, 0.2269, 0.0745], size: [0.26, 0.015, 0.149]}
  - {id: 6, shape: cylinder, xyz: [0.5673, 0.1127, 0.06], radius: 0.03, length: 0.12}
goals:
  - {t: 0, xyz: [0.5673, 0.1127, 0.09], quat: [0, 0, 1, 0], approach: 0.1, allowed_contacts: [6]}
success: {pos_tol: 0.02, ori_tol: 0.1}
