# Task (ii) of §4.3.2 (Table 4.4): six far goals one after the other, no obstacles.
name: far-goals
task: ii
robot: ../robots/jaco2.yaml
duration_s: 36
planner_rate_hz: 100
goals:
  - {t: 0,  offset: [0.15, 0.25, 0.10]}
  - {t: 6,  offset: [0.10, -0.25, 0.20]}
  - {t: 12, offset: [-0.10, -0.30, -0.05]}
  - {t: 18, offset: [0.20, 0.00, -0.15]}
  - {t: 24, offset: [-0.05, 0.30, 0.15]}
  - {t: 30, offset: [0.0, 0.0, 0.0]}
success: {pos_tol: 0.05, ori_tol: 0.35}
paper: {path_length_normalized: 1.365, plan_ms_mean: 84.8, mean_joint_velocity: 0.1427,
        pos_sq_err: 2.10e-3, quat_sq_err: 2.70e-3, success_rate: 1.0}
