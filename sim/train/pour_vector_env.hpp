// PourVectorEnv: N PourEnvs on the reduced-order model with PourNet's curriculum (Fig. 6.6) and
// domain randomisation (§6.5.6.1): each new episode draws, from the process's seeded generator,
// a liquid of the current lesson (its parameters scaled by the lesson's randomisation), a source
// container of the config's list with diameter and depth scaled by U[1 - s, 1 + s], a target in
// targets_g and an episode seed. Actions [-1, 1]^2 scale to the env's maximum speeds.
// Checkpoints store each env's episode spec and the actions taken so far; restoring replays
// them on the deterministic ROM, so a resumed run continues bit-identically.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <random>

#include "host/pour/mlp_policy.hpp"
#include "sim/pour/pour_env.hpp"
#include "sim/pour/rom.hpp"
#include "sim/train/train_config.hpp"
#include "sim/train/vector_env.hpp"

namespace sai::sim::train {

struct EpisodeSpec {
  int lesson = 0, liquid = 0, container = 0;
  double diameter = 0.0, depth = 0.0, target_g = 0.0;
  std::uint64_t seed = 0;
};

class PourVectorEnv final : public VectorEnv {
 public:
  // config_dir holds liquids/ and containers/. Environment i of `rank` draws its episodes from
  // a generator keyed by its global index rank * envs + i: one process with 2N environments and
  // two with N run the same episodes.
  static Result<std::unique_ptr<PourVectorEnv>> create(const TrainConfig& config,
                                                       const std::filesystem::path& config_dir,
                                                       const pour::RomTable& rom, int rank);
  int size() const override { return static_cast<int>(envs_.size()); }
  // The 12-D observation, then config.features (host::pour::PolicyFeatures).
  int obs_dim() const override { return obs_dim_; }
  int act_dim() const override { return 2; }
  void observe(std::vector<float>& obs) const override;
  void step(const std::vector<float>& actions, StepBatch& out) override;
  void set_progress(double progress) override { lesson_ = config_.lesson_at(progress); }
  int lesson() const override { return lesson_; }
  std::string save_state() const override;
  Result<void> load_state(const std::string& state) override;

  const EpisodeSpec& spec(int env) const { return slots_[static_cast<std::size_t>(env)].spec; }
  const std::vector<liquid::LiquidProfile>& liquids() const { return liquids_; }

 private:
  struct Slot {
    EpisodeSpec spec;
    std::vector<float> actions;  // this episode's actions so far (replay on restore)
    pour::Observation obs{};
    host::pour::PolicyFeatures features;
    std::array<double, host::pour::kMaxFeatures> feat{};
    double ret = 0.0;
    int length = 0;
  };
  PourVectorEnv(const TrainConfig& c)
      : config_(c), obs_dim_(12 + static_cast<int>(c.features.size())) {}
  EpisodeSpec draw_spec(std::size_t i);
  // The slot's observation: obs and the history features after one more control step.
  void set_obs(Slot& slot, const pour::Observation& obs) const;
  void write_obs(const Slot& slot, float* out) const;
  Result<void> start(std::size_t i, const EpisodeSpec& spec);

  TrainConfig config_;
  int obs_dim_ = 12;
  std::vector<liquid::LiquidProfile> liquids_;  // every liquid named by the curriculum
  std::vector<std::vector<int>> lesson_liquids_;
  std::vector<liquid::ContainerSpec> containers_;
  liquid::ContainerSpec receiver_;
  std::vector<std::unique_ptr<pour::PourEnv>> envs_;
  std::vector<Slot> slots_;
  std::vector<std::mt19937_64> rngs_;  // per environment
  int lesson_ = 0;
};

}  // namespace sai::sim::train
