# Skill-CPD parameters of the 3-D feeding task (docs/skills.md "3D feeding task"): dissertation
# Table 5.2, row "3D Real" (n = 5 demonstrations, K = 5, lambda_minconf 0.8, Delta_t 33 ms,
# Delta_d 1 cm, lambda_deadline 50 ms) and §5.4.1 (CPD beta = lambda = 3); the rest as
# skill_cpd.yaml. Units: positions in cm (the importer writes cm), times as named.
hsmm:
  states: 5                  # K (Table 5.2, 3D Real)
  sample_period_s: 0.01      # sai-skills import-record resamples to 0.01 s
  max_iterations: 100
  tolerance: 1.0e-6
  covariance_prior: 0.01
  min_duration_stddev: 2.0
recognition:
  min_confidence: 0.8        # lambda_minconf (Table 5.2, 3D Real)
netmon:
  deadline_ms: 50            # lambda_deadline
arbitration:
  update_period_ms: 33       # Delta_t
  resample_step_cm: 1.0      # Delta_d (Table 5.2, 3D Real)
  window_steps: 10           # w (eq. 5.9)
  rigid_error_cm: 0.1        # P_rigid_error
  alpha_step: 0.1            # eq. 5.10
lqt:
  control_weight: 1.0e-5
cpd:
  w: 0.1
  beta: 3.0
  lambda: 3.0
  max_iterations: 150
  tolerance: 1.0e-8
  time_budget_ms: 8
  kernel: direct
  low_rank: 40
