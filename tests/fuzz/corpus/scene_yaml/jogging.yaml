# Task (i) of §4.3.2 (Table 4.3): jogging, small steps near the current pose, no obstacles;
# no prediction needed: ph = ch = 1.
name: jogging
task: i
robot: ../robots/jaco2.yaml
duration_s: 10
planner_rate_hz: 100
# Weights as far-goals.yaml (docs/nmpc.md, "Weights"); with Table 4.2's one 1-s step of ten
# ended 2.1 cm short.
nmpc: {ph: 1, ch: 1, q_quat: 2, pf_quat: 20, r: 0.2}
goals:
  - {t: 0, offset: [0.02, 0.0, 0.0]}
  - {t: 1, offset: [0.04, 0.0, 0.0]}
  - {t: 2, offset: [0.04, 0.02, 0.0]}
  - {t: 3, offset: [0.04, 0.04, 0.0]}
  - {t: 4, offset: [0.04, 0.04, 0.02]}
  - {t: 5, offset: [0.02, 0.04, 0.02]}
  - {t: 6, offset: [0.0, 0.04, 0.02]}
  - {t: 7, offset: [0.0, 0.02, 0.02]}
  - {t: 8, offset: [0.0, 0.0, 0.02]}
  - {t: 9, offset: [0.0, 0.0, 0.0]}
success: {pos_tol: 0.02, ori_tol: 0.1}
paper: {path_length_normalized: 1.0, plan_ms_mean: 16, mean_joint_velocity: 0.033,
        pos_sq_err: 1.10e-3, quat_sq_err: 1.90e-3, success_rate: 1.0}
