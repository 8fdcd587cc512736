# Skill-CPD defaults (issue 5, docs/skills.md): dissertation Table 5.2, row "2D Sim", and §5.4.1
# (CPD beta = lambda = 3). Units: positions in cm (1 data unit = 1 cm), times as named.
hsmm:
  states: 15                 # K (Table 5.2 has 5; 15 recognises held-out letters better, docs/skills.md)
  sample_period_s: 0.01      # the letters2d sample period (README: dt = 0.01 s)
  max_iterations: 100
  tolerance: 1.0e-6          # relative change of the EM objective
  covariance_prior: 0.01     # eps in Sigma = (S + eps I + n0 Sigma0) / (N_k + n0)
  min_duration_stddev: 2.0   # samples
  shrinkage_count: 50        # n0: pseudo-samples of the covariance prior (0 = off; chosen by CV)
  shrinkage_scale: 0.005     # Sigma0 = scale * diag(variance of the skill's observations)
  emission_dof: 0            # 0 = Gaussian emissions; > 0 = Student-t (not better on letters2d)
recognition:
  min_confidence: 0.9        # lambda_minconf (Table 5.2, 2D Sim)
  template_sigma_cm: 0.2     # nearest-demonstration term (DTW against the training demos); 0 = HSMM only
  template_band: 10          # DTW band half width [samples]
  template_velocity_s: 0.2   # weight of velocity in the DTW features [s]
  template_memory_s: 0.05    # the DTW cost forgets older samples with this time constant
netmon:
  deadline_ms: 50            # lambda_deadline
arbitration:
  update_period_ms: 33       # Delta_t
  resample_step_cm: 0.6      # Delta_d; also the largest goal step outside direct teleoperation
  window_steps: 10           # w, closest-step window (eq. 5.9)
  rigid_error_cm: 0.1        # P_rigid_error (Algorithm 3)
  on_skill_error_cm: 0.01    # time-aligned fit residual <= this: operator replays the skill; follow it (eq. 5.9)
  alpha_step: 0.1            # eq. 5.10 (hand-back blend; rate-limited to Delta_d, docs/skills.md)
lqt:
  control_weight: 1.0e-5     # R = r I (u in cm/s^2; larger lags the reference)
cpd:
  w: 0.1                     # outlier weight
  beta: 3.0                  # non-rigid kernel width [cm]
  lambda: 3.0                # non-rigid regularisation
  max_iterations: 150
  tolerance: 1.0e-6          # relative change of the negative log-likelihood (Myronenko: 1e-5)
  time_budget_ms: 8          # per registration step (the switch budget is 10 ms)
  kernel: low_rank           # direct | low_rank (Nystroem G ~ F F^T, O(M k^2) M-step)
  low_rank: 40               # k, landmarks of the low-rank kernel
  coarse_levels: 2           # rigid/affine: EM on every 4th, then 2nd point while sigma is wide (0 = off)
  coarse_switch: 1.0         # leave level l once sigma < coarse_switch * 2^l * mean point spacing
  accelerate: false          # rigid/affine: SQUAREM extrapolation (off: other optima on partial letters)
