// PpoTrainer: PPO (clipped surrogate, eq. 2.69; GAE(lambda); clipped value loss; entropy bonus;
// gradient-norm clipping; per-minibatch advantage normalisation; the learning rate is the
// caller's, decayed linearly by the training loop) with an optional intrinsic curiosity module
// (Pathak et al. 2017: feature encoder phi, inverse model (phi(s), phi(s')) -> a, forward model
// (phi(s), a) -> phi(s'); loss (1 - beta) L_inverse + beta L_forward; intrinsic reward
// eta / 2 ||phi_hat(s') - phi(s')||^2 added to the extrinsic one), on any VectorEnv.
// Gaussian MLP policy with a state-independent log std, separate MLP value; observations
// normalised by running statistics (merged over MPI ranks). LibTorch, one thread, CPU.
// Randomness after initialisation comes from the trainer's own generator (actions, minibatch
// order), so save()/load() resume bit-identically. Only sim/train includes this header's .cpp
// dependencies (LibTorch); nothing else links it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "host/pour/policy_file.hpp"
#include "sim/train/train_config.hpp"
#include "sim/train/vector_env.hpp"

namespace sai::sim::train {

// Sum-all-reduce across processes (MPI in sai-train; identity when alone).
class Reducer {
 public:
  virtual ~Reducer() = default;
  virtual int size() const { return 1; }
  virtual int rank() const { return 0; }
  virtual void sum(double* /*data*/, int /*n*/) {}
  virtual void sum(float* /*data*/, int /*n*/) {}
  virtual void broadcast(float* /*data*/, int /*n*/) {}
};

struct UpdateStats {
  double extrinsic_reward = 0.0;  // mean per step
  double intrinsic_reward = 0.0;
  double policy_loss = 0.0, value_loss = 0.0, entropy = 0.0, approx_kl = 0.0, clip_fraction = 0.0;
  double icm_inverse_loss = 0.0, icm_forward_loss = 0.0;
  double grad_norm = 0.0;
};

class PpoTrainer {
 public:
  PpoTrainer(const TrainConfig& config, int obs_dim, int act_dim, Reducer* reducer = nullptr);
  ~PpoTrainer();
  PpoTrainer(const PpoTrainer&) = delete;
  PpoTrainer& operator=(const PpoTrainer&) = delete;

  // One rollout of config.rollout_steps on `env` and one PPO (+ ICM) update at `lr`.
  UpdateStats iterate(VectorEnv& env, double lr, std::vector<EpisodeEnd>& ended);

  // Everything: networks, optimisers, normaliser, generator, counters.
  std::string save() const;
  Result<void> load(const std::string& bytes);

  // The actor's mean network + normaliser as a policy file (weights as trained).
  host::pour::PolicyFile export_policy(const std::vector<double>& action_scale) const;
  // Actor mean (before clamping) on raw observations [n x obs_dim], as LibTorch computes it.
  std::vector<float> actor_mean(const std::vector<float>& obs) const;
  // Value estimate on raw observations.
  std::vector<float> value(const std::vector<float>& obs) const;
  // ICM losses (inverse, forward) on a batch of raw transitions, without training.
  std::pair<double, double> icm_losses(const std::vector<float>& obs,
                                       const std::vector<float>& actions,
                                       const std::vector<float>& next_obs) const;
  // Trains the ICM only, one step on the batch (tests).
  void train_icm(const std::vector<float>& obs, const std::vector<float>& actions,
                 const std::vector<float>& next_obs);
  long long updates() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sai::sim::train
