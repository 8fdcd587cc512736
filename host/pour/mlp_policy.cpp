#include "host/pour/mlp_policy.hpp"

#include <algorithm>

namespace sai::host::pour {

MlpPolicy::MlpPolicy(PolicyFile file) : file_(std::move(file)), in_(PolicyFile::kObsDim) {
  buf_.reserve(file_.layers.size());
  for (const auto& l : file_.layers) buf_.emplace_back(Eigen::VectorXd::Zero(l.weight.rows()));
}

const Eigen::VectorXd& MlpPolicy::forward(const PourObservation& obs) {
  const double c = file_.obs_clip;
  for (int i = 0; i < PolicyFile::kObsDim; ++i) {
    in_(i) = std::clamp((obs[static_cast<std::size_t>(i)] - file_.obs_mean(i)) / file_.obs_std(i),
                        -c, c);
  }
  const Eigen::VectorXd* x = &in_;
  for (std::size_t k = 0; k < file_.layers.size(); ++k) {
    const PolicyLayer& l = file_.layers[k];
    Eigen::VectorXd& y = buf_[k];
    y.noalias() = l.weight * *x;
    y += l.bias;
    switch (l.activation) {
      case Activation::kTanh:
        y = y.array().tanh().matrix();
        break;
      case Activation::kRelu:
        y = y.cwiseMax(0.0);
        break;
      case Activation::kIdentity:
        break;
    }
    x = &y;
  }
  return *x;
}

PourCommand MlpPolicy::act(const PourObservation& obs) {
  const Eigen::VectorXd& y = forward(obs);
  PourCommand c;
  c.rotation_speed = std::clamp(y(0), -1.0, 1.0) * file_.action_scale(0);
  c.translation_speed = std::clamp(y(1), -1.0, 1.0) * file_.action_scale(1);
  return c;
}

}  // namespace sai::host::pour
