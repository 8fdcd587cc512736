// VectorEnv: N environments stepped together - what the PPO trainer learns on. The pouring
// implementation (PourVectorEnv, pour_vector_env.hpp) runs PourEnv on the ROM with the
// curriculum and domain randomisation; tests use small known problems.
// Actions are in [-1, 1]^act_dim (the trainer clamps its Gaussian samples); a finished episode
// is reset at once (its terminal observation is reported, the new one is observed next).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "shared/error.hpp"

namespace sai::sim::train {

struct EpisodeEnd {
  int env = 0;
  int lesson = 0;
  double return_ = 0.0;  // extrinsic
  int length = 0;
  double error_g = 0.0;  // task error (pouring: |weight - target| at the end)
  double spill_g = 0.0;
};

struct StepBatch {
  std::vector<float> rewards;       // [n]
  std::vector<std::uint8_t> dones;  // [n]
  std::vector<float> terminal_obs;  // [n x obs_dim]: the observation the step produced
  std::vector<EpisodeEnd> ended;    // episodes that finished in this step
};

class VectorEnv {
 public:
  virtual ~VectorEnv() = default;
  virtual int size() const = 0;
  virtual int obs_dim() const = 0;
  virtual int act_dim() const = 0;
  virtual void observe(std::vector<float>& obs) const = 0;  // [n x obs_dim]
  virtual void step(const std::vector<float>& actions, StepBatch& out) = 0;
  // Training progress in [0, 1] (the curriculum picks its lesson from it).
  virtual void set_progress(double) {}
  virtual int lesson() const { return 0; }
  // Everything needed to continue bit-identically after a checkpoint.
  virtual std::string save_state() const = 0;
  virtual Result<void> load_state(const std::string& state) = 0;
};

}  // namespace sai::sim::train
