# §4.4-4.5: Panda with joint-position limits (Table 4.7) and a moving obstacle; goals that drive
# joint 4 toward its extension limit and joint 1 far round.
name: panda-limits
task: panda
robot: ../robots/panda.yaml
duration_s: 12
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: sphere, radius: 0.06, xyz: [0.45, 0.6, 0.45], velocity: [0.0, -0.1, 0.0]}
goals:
  - {t: 0, xyz: [0.70, 0.0, 0.30]}
  - {t: 6, xyz: [0.0, 0.55, 0.45]}
success: {pos_tol: 0.05, ori_tol: 0.35}
