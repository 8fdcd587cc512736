# MotionBenchMaker-like 'table_pick' instance 1 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.5264, -0.0588, 0.12]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-table_pick-1
task: mbm-table_pick
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.5981, 0.0347, -0.02], size: [0.6, 1, 0.04]}
  - {id: 2, shape: cylinder, xyz: [0.5264, -0.0588, 0.075], radius: 0.03, length: 0.15}
  - {id: 3, shape: box, xyz: [0.6606, 0.2021, 0.0338], size: [0.0651, 0.053, 0.0675]}
  - {id: 4, shape: cylinder, xyz: [0.7049, -0.3485, 0.0478], radius: 0.0234, length: 0.0956}
  - {id: 5, shape: box, xyz: [0.7781, 0.281, 0.0312], size: [0.0562, 0.0682, 0.0624]}
  - {id: 6, shape: box, xyz: [0.5525, -0.1984, 0.0469], size: [0.0467, 0.0531, 0.0938]}
goals:
  - {t: 0, xyz: [0.5264, -0.0588, 0.12], quat: [0, 0, 1, 0], approach: 0.1, allowed_contacts: [2]}
success: {pos_tol: 0.02, ori_tol: 0.1}
