# MotionBenchMaker-like 'cage' instance 1 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.5469, -0.0306, 0.07]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-cage-1
task: mbm-cage
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.5675, -0.0089, -0.01], size: [0.32, 0.32, 0.02]}
  - {id: 2, shape: box, xyz: [0.5675, -0.0089, 0.3341], size: [0.32, 0.32, 0.02]}
  - {id: 3, shape: box, xyz: [0.4075, -0.1689, 0.167], size: [0.02, 0.02, 0.3341]}
  - {id: 4, shape: box, xyz: [0.4075, 0.1511, 0.167], size: [0.02, 0.02, 0.3341]}
  - {id: 5, shape: box, xyz: [0.7275, -0.1689, 0.167], size: [0.02, 0.02, 0.3341]}
  - {id: 6, shape: box, xyz: [0.7275, 0.1511, 0.167], size: [0.02, 0.02, 0.3341]}
  - {id: 7, shape: box, xyz: [0.7275, -0.0089, 0.167], size: [0.02, 0.32, 0.3341]}
  - {id: 8, shape: cylinder, xyz: [0.5469, -0.0306, 0.07], radius: 0.03, length: 0.14}
goals:
  - {t: 0, xyz: [0.5469, -0.0306, 0.07], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [8]}
success: {pos_tol: 0.02, ori_tol: 0.1}
