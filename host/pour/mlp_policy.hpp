// MlpPolicy: PourNet's forward pass in Eigen (issue 15 §4), from a PolicyFile. Deterministic
// (the Gaussian policy's mean); every buffer is allocated in the constructor, act() allocates
// nothing (tests prove it with the allocation counter and EIGEN_RUNTIME_NO_MALLOC).
#pragma once

#include <array>
#include <vector>

#include "host/pour/policy_file.hpp"

namespace sai::host::pour {

using PourObservation = std::array<double, PolicyFile::kObsDim>;

struct PourCommand {
  double rotation_speed = 0.0;     // rad/s
  double translation_speed = 0.0;  // m/s
};

class MlpPolicy {
 public:
  explicit MlpPolicy(PolicyFile file);
  // Raw network output (before clamping and scaling), e.g. to compare with the trainer.
  const Eigen::VectorXd& forward(const PourObservation& obs);
  PourCommand act(const PourObservation& obs);
  const PolicyFile& file() const { return file_; }

 private:
  PolicyFile file_;
  Eigen::VectorXd in_;
  std::vector<Eigen::VectorXd> buf_;
};

}  // namespace sai::host::pour
