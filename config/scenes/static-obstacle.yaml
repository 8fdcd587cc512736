# Task (iii) of §4.3.2 (Table 4.5, Fig. 4.8a): a far goal behind a static box.
name: static-obstacle
task: iii
robot: ../robots/jaco2.yaml
duration_s: 15
planner_rate_hz: 100
obstacles:
  - {id: 1, shape: box, xyz: [0.56, -0.22, 0.57], size: [0.20, 0.04, 0.20]}
goals:
  - {t: 0, offset: [0.0, -0.45, -0.05]}
# Success counts the position only, as for Table 4.5's sampling baselines (orientation goal
# discarded); the orientation error is still reported.
success: {pos_tol: 0.05, orientation: false}
paper: {path_length_normalized: 1.76, plan_ms_mean: 88, mean_joint_velocity: 0.063,
        pos_sq_err: 1.66e-3, quat_sq_err: 8.60e-3, success_rate: 1.0,
        rrtconnect_path_length_normalized: 5.6, rrtconnect_plan_ms_mean: 300}
