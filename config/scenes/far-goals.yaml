# Task (ii) of §4.3.2 (Table 4.4): six far goals one after the other, no obstacles.
name: far-goals
task: ii
robot: ../robots/jaco2.yaml
duration_s: 36
planner_rate_hz: 100
# nmpc: Table 4.2's Q_quat 0.1 / P_f quat 10 against R 2 make the orientation a ~7-10 s time
# constant (docs/nmpc.md, "Weights"): the orientation drifts while the position converges and
# does not come back within a segment. These weights (orientation x20, R / 10) converge pose
# errors to < 1e-3 within each segment.
nmpc: {q_quat: 2, pf_quat: 20, r: 0.2}
goals:
  - {t: 0,  offset: [0.15, 0.25, 0.10]}
  - {t: 6,  offset: [0.10, -0.25, 0.20]}
  - {t: 12, offset: [-0.10, -0.30, -0.05]}
  - {t: 18, offset: [0.20, 0.00, -0.15]}
  - {t: 24, offset: [-0.05, 0.30, 0.15]}
  - {t: 30, offset: [0.0, 0.0, 0.0]}
# Success: position within 5 cm and |Pi_d xi| <= 0.05 (about 5.7 deg) at the end of each goal.
success: {pos_tol: 0.05, ori_tol: 0.05}
paper: {path_length_normalized: 1.365, plan_ms_mean: 84.8, mean_joint_velocity: 0.1427,
        pos_sq_err: 2.10e-3, quat_sq_err: 2.70e-3, success_rate: 1.0}
