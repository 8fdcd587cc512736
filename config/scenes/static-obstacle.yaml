# Task (iii) of §4.3.2 (Table 4.5, Fig. 4.8a): a far goal behind a static box.
name: static-obstacle
task: iii
robot: ../robots/jaco2.yaml
duration_s: 15
planner_rate_hz: 100
# nmpc: Table 4.2's Q_quat 0.1 / P_f quat 10 against R 2 make the orientation a ~7-10 s time
# constant (docs/nmpc.md, "Weights"): the orientation drifts while the position converges and
# does not come back within a segment. These weights (orientation x20, R / 10) converge pose
# errors to < 1e-3 within each segment.
nmpc: {q_quat: 2, pf_quat: 20, r: 0.2}
obstacles:
  - {id: 1, shape: box, xyz: [0.56, -0.22, 0.57], size: [0.20, 0.04, 0.20]}
goals:
  - {t: 0, offset: [0.0, -0.45, -0.05]}
# Success: position within 5 cm and |Pi_d xi| <= 0.05 (about 5.7 deg). (Table 4.5's sampling
# baselines had the orientation goal discarded; `orientation: false` would count position only.)
success: {pos_tol: 0.05, ori_tol: 0.05}
paper: {path_length_normalized: 1.76, plan_ms_mean: 88, mean_joint_velocity: 0.063,
        pos_sq_err: 1.66e-3, quat_sq_err: 8.60e-3, success_rate: 1.0,
        rrtconnect_path_length_normalized: 5.6, rrtconnect_plan_ms_mean: 300}
