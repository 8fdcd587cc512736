// MlpPolicy: PourNet's forward pass in Eigen (issue 15 §4), from a PolicyFile. Deterministic
// (the Gaussian policy's mean); every buffer is allocated in the constructor, act() allocates
// nothing (tests prove it with the allocation counter and EIGEN_RUNTIME_NO_MALLOC).
//
// PolicyFeatures: inputs a memoryless network cannot get from one observation, computed from the
// observations' history and appended after the 12-D observation (the policy file lists them):
//   weight_rate_gps   d(filtered weight)/dt, smoothed by a first-order filter of 0.2 s (g/s):
//                     the measured flow, what the PD controller differentiates
//   tilt_rate_radps   d(tilt)/dt over the last step (rad/s): with the tilt, where the flow is
//                     heading while the scale still shows the past (~0.3 s behind)
// The first update after reset() gives 0 for both. The trainer (sim/train) computes them with
// the same class, so training and sai-host see the same inputs.
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include "host/pour/policy_file.hpp"

namespace sai::host::pour {

using PourObservation = std::array<double, PolicyFile::kObsDim>;

inline constexpr std::array<const char*, 2> kFeatureNames = {"weight_rate_gps", "tilt_rate_radps"};
inline constexpr int kMaxFeatures = static_cast<int>(kFeatureNames.size());

// Index into kFeatureNames, -1 if unknown.
int feature_index(std::string_view name);

class PolicyFeatures {
 public:
  PolicyFeatures() = default;
  // names must be known (PolicyFile::validate checks); unknown names are ignored.
  explicit PolicyFeatures(const std::vector<std::string>& names);
  int count() const { return count_; }
  void reset() { have_ = false, rate_ = 0.0, tilt_rate_ = 0.0; }
  // Advances by one control step of dt and writes count() values to out.
  void update(const PourObservation& obs, double dt, double* out);

 private:
  std::array<int, kMaxFeatures> which_{};
  int count_ = 0;
  bool have_ = false;
  double last_w_ = 0.0, last_tilt_ = 0.0, rate_ = 0.0, tilt_rate_ = 0.0;
};

struct PourCommand {
  double rotation_speed = 0.0;     // rad/s
  double translation_speed = 0.0;  // m/s
};

class MlpPolicy {
 public:
  explicit MlpPolicy(PolicyFile file);
  // Raw network output (before clamping and scaling) for the observation and the current
  // feature values (zero before the first act()), e.g. to compare with the trainer.
  const Eigen::VectorXd& forward(const PourObservation& obs);
  // Raw network output for a full input of file().obs_dim() values (observation + features).
  const Eigen::VectorXd& forward_input(const double* input);
  // One control step: updates the history features by dt, then the mean action.
  PourCommand act(const PourObservation& obs, double dt);
  // Starts a new pour (history features back to their initial state).
  void reset();
  const PolicyFile& file() const { return file_; }

 private:
  const Eigen::VectorXd& run();
  PolicyFile file_;
  PolicyFeatures features_;
  Eigen::VectorXd in_;
  std::array<double, kMaxFeatures> feat_{};
  std::vector<Eigen::VectorXd> buf_;
};

}  // namespace sai::host::pour
