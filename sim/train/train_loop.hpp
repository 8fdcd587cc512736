// The training run behind `sai-train --config F --out DIR` (docs/pournet.md): PourVectorEnv on
// the ROM + PpoTrainer, curriculum by progress, linear learning-rate decay, a CSV row per update
// (DIR/log.csv), a progress line with steps/s and ETA, checkpoints (DIR/checkpoint-rank<R>.bin,
// atomic; --resume continues bit-identically), the policy file DIR/pournet.policy at the end.
#pragma once

#include <filesystem>
#include <string>

#include "sim/train/ppo.hpp"

namespace sai::sim::train {

struct TrainOptions {
  std::filesystem::path config_file, out_dir, config_dir;
  long long steps = 0;  // > 0 overrides the config
  int envs = 0;         // > 0 overrides
  long long seed = -1;  // >= 0 overrides
  bool resume = false;
  bool icm_off = false;  // --no-icm (ablation curves)
  bool progress = true;
  long long stop_after_updates = 0;  // > 0: checkpoint and return after this many updates
                                     // (a paused run; --resume continues it)
  std::string command;               // recorded in the policy file
};

struct TrainSummary {
  long long steps = 0;
  long long updates = 0;
  double wall_s = 0.0;
  double steps_per_min = 0.0;
  std::filesystem::path policy;
};

// The ROM coefficient file named by the config, resolved against the working directory, then
// the folder above config_dir.
std::filesystem::path resolve_rom(const TrainConfig& c, const std::filesystem::path& config_dir);

Result<TrainSummary> run_training(const TrainOptions& options, Reducer& reducer);

}  // namespace sai::sim::train
