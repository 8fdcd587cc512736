# MotionBenchMaker-like 'bookshelf_tall' instance 2 (scripts/gen-mbm-scenes.py; do not edit).
# Target cylinder grasp [0.6083, 0.0575, 0.59]; goal = pre-grasp 0.1 m back along the tool z.
name: mbm-bookshelf_tall-2
task: mbm-bookshelf_tall
robot: ../../robots/panda.yaml
duration_s: 10
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.6783, -0.0489, 0], size: [0.3, 0.7, 0.02]}
  - {id: 2, shape: box, xyz: [0.6783, -0.0489, 0.26], size: [0.3, 0.7, 0.02]}
  - {id: 3, shape: box, xyz: [0.6783, -0.0489, 0.52], size: [0.3, 0.7, 0.02]}
  - {id: 4, shape: box, xyz: [0.6783, -0.0489, 0.78], size: [0.3, 0.7, 0.02]}
  - {id: 5, shape: box, xyz: [0.6783, -0.0489, 1.04], size: [0.3, 0.7, 0.02]}
  - {id: 6, shape: box, xyz: [0.6783, -0.4089, 0.53], size: [0.3, 0.02, 1.06]}
  - {id: 7, shape: box, xyz: [0.6783, 0.3111, 0.53], size: [0.3, 0.02, 1.06]}
  - {id: 8, shape: box, xyz: [0.8383, -0.0489, 0.53], size: [0.02, 0.74, 1.06]}
  - {id: 9, shape: cylinder, xyz: [0.6083, 0.0575, 0.59], radius: 0.03, length: 0.12}
  - {id: 10, shape: box, xyz: [0.6517, 0.23, 0.5642], size: [0.0445, 0.0475, 0.0685]}
  - {id: 11, shape: cylinder, xyz: [0.7321, -0.2892, 0.5839], radius: 0.0326, length: 0.1078}
goals:
  - {t: 0, xyz: [0.6083, 0.0575, 0.59], quat: [0.70710678, 0, 0.70710678, 0], approach: 0.1, allowed_contacts: [9]}
success: {pos_tol: 0.02, ori_tol: 0.1}
