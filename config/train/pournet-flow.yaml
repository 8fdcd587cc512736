# Variant of pournet-shaped.yaml (session 24) whose policy also sees the measured flow and the
# tilt rate (`features`, host/pour/mlp_policy.hpp: PolicyFeatures), so that a memoryless MLP can
# anticipate the ~0.3 s the scale lags behind the pour (docs/pournet.md: diagnosis).
# Variant of pournet.yaml with reward shaping beyond Algorithm 5 (env.error_penalty_per_g,
# env.spill_penalty_per_g): the sparse paper reward alone did not learn within our budget
# (docs/pournet.md has both curves). Everything else as pournet.yaml.
# PourNet training (sai-train --config config/train/pournet.yaml --out DIR; docs/pournet.md).
# Fields are checked on load (unknown keys are errors); the policy file embeds this text.
seed: 1
steps: 3000000            # environment steps over all envs (and MPI ranks)
envs: 32                  # vectorised ROM environments per process
rollout_steps: 128        # steps per env between updates
epochs: 4
minibatches: 4
gamma: 0.99
lambda: 0.95
clip: 0.2                 # PPO ratio clip (eq. 2.69)
value_clip: 0.2
value_coef: 0.5
entropy_coef: 0.001
max_grad_norm: 0.5
learning_rate: 3.0e-4     # decayed linearly to 0 over `steps`
features: [weight_rate_gps, tilt_rate_radps]
hidden: [64, 64, 64]      # 3 hidden layers, as the author's shipped models (width: budget, see docs)
activation: tanh
init_log_std: -0.7
icm:
  enabled: true
  feature_dim: 16
  hidden: 64
  beta: 0.2               # forward-loss weight (1 - beta on the inverse loss)
  eta: 0.01               # intrinsic reward scale
  learning_rate: 1.0e-3
env:
  control_period_s: 0.05
  max_steps: 300
  tolerance_g: 5.0
  fill_ml: 250
  max_rotation_speed: 1.5
  max_translation_speed: 0.2
  error_penalty_per_g: 0.01  # shaping beyond Algorithm 5: -0.01 per g of final |error|
  spill_penalty_per_g: 0.01  # and per g spilled (docs/pournet.md: why)
targets_g: [40, 220]      # uniform
# Fig. 6.6: lessons of increasing difficulty over the liquid parameters (25 / 25 / 50 % of the
# steps); `randomization` x scales density, viscosity, cohesion, adhesion, surface tension by
# U[1 - x, 1 + x] (rest distance by half of that), on top of the lesson's liquids.
curriculum:
  - {fraction: 0.25, liquids: [water, ink], randomization: 0.1}
  - {fraction: 0.25, liquids: [water, ink, oil, glycerine], randomization: 0.2}
  - {fraction: 0.50, liquids: [water, ink, oil, glycerine, honey, ketchup], randomization: 0.3}
containers: [cup, mug]    # training sources; geometry randomised by `container_scale`
container_scale: 0.1      # diameter and depth x U[1 - s, 1 + s]
receiver: bowl
rom: config/train/rom.yaml
checkpoint_every: 20      # updates
