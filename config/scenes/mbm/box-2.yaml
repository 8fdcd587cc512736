# MotionBenchMaker-like 'box' instance 2 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.5733, 0.0305, 0.09]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-box-2
task: mbm-box
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.5682, 0.0001, -0.01], size: [0.29, 0.29, 0.02]}
  - {id: 2, shape: box, xyz: [0.4307, 0.0001, 0.0806], size: [0.015, 0.29, 0.1611]}
  - {id: 3, shape: box, xyz: [0.5682, -0.1374, 0.0806], size: [0.26, 0.015, 0.1611]}
  - {id: 4, shape: box, xyz: [0.7057, 0.0001, 0.0806], size: [0.015, 0.29, 0.1611]}
  - {id: 5, shape: box, xyz: [0.5682, 0.1376, 0.0806], size: [0.26, 0.015, 0.1611]}
  - {id: 6, shape: cylinder, xyz: [0.5733, 0.0305, 0.06], radius: 0.03, length: 0.12}
goals:
  - {t: 0, xyz: [0.5733, 0.0305, 0.09], quat: [0, 0, 1, 0], approach: 0.1, allowed_contacts: [6]}
success: {pos_tol: 0.02, ori_tol: 0.1}
