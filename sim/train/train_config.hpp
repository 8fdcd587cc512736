// PourNet training configuration (config/train/pournet.yaml, docs/pournet.md). Loading checks
// every field's type and range and rejects unknown keys; errors name the file and the field.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "shared/error.hpp"

namespace sai::sim::train {

struct Lesson {
  double fraction = 1.0;             // share of the training steps
  std::vector<std::string> liquids;  // config/liquids/<name>.yaml
  double randomization = 0.0;        // liquid parameter factors U[1 - x, 1 + x]
};

struct IcmConfig {
  bool enabled = true;
  int feature_dim = 16;
  int hidden = 64;
  double beta = 0.2;
  double eta = 0.01;
  double learning_rate = 1e-3;
};

struct TrainEnvConfig {
  double control_period_s = 0.05;
  int max_steps = 300;
  double tolerance_g = 5.0;
  double fill_ml = 250.0;
  double max_rotation_speed = 1.5;
  double max_translation_speed = 0.2;
  double error_penalty_per_g = 0.0;  // shaping beyond Algorithm 5 (0: the paper's reward)
  double spill_penalty_per_g = 0.0;
};

struct TrainConfig {
  std::uint64_t seed = 1;
  long long steps = 1000000;
  int envs = 32;
  int rollout_steps = 128;
  int epochs = 4;
  int minibatches = 4;
  double gamma = 0.99, lambda = 0.95, clip = 0.2, value_clip = 0.2, value_coef = 0.5;
  double entropy_coef = 0.001, max_grad_norm = 0.5, learning_rate = 3e-4;
  std::vector<int> hidden{64, 64, 64};
  std::string activation = "tanh";
  // History features appended to the 12-D observation (host/pour/mlp_policy.hpp: PolicyFeatures;
  // weight_rate_gps, tilt_rate_radps); empty: the observation alone.
  std::vector<std::string> features;
  double init_log_std = -0.7;
  IcmConfig icm;
  TrainEnvConfig env;
  double target_min_g = 40.0, target_max_g = 220.0;
  std::vector<Lesson> curriculum;
  std::vector<std::string> containers{"cup"};
  double container_scale = 0.0;
  std::string receiver = "bowl";
  std::string rom = "config/train/rom.yaml";
  int checkpoint_every = 20;
  std::string text;  // the YAML as read (embedded in checkpoints and policy files)

  static Result<TrainConfig> load(const std::filesystem::path& file);
  static Result<TrainConfig> parse(const std::string& yaml, const std::string& where);
  Result<void> validate(const std::string& where) const;
  // Lesson index for a training progress in [0, 1] (cumulative fractions).
  int lesson_at(double progress) const;
};

}  // namespace sai::sim::train
