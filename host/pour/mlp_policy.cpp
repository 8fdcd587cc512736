#include "host/pour/mlp_policy.hpp"

#include <algorithm>

namespace sai::host::pour {

int feature_index(std::string_view name) {
  for (int i = 0; i < kMaxFeatures; ++i) {
    if (name == kFeatureNames[static_cast<std::size_t>(i)]) return i;
  }
  return -1;
}

PolicyFeatures::PolicyFeatures(const std::vector<std::string>& names) {
  for (const std::string& n : names) {
    const int k = feature_index(n);
    if (k >= 0 && count_ < kMaxFeatures) which_[static_cast<std::size_t>(count_++)] = k;
  }
}

void PolicyFeatures::update(const PourObservation& obs, double dt, double* out) {
  const double w = obs[7], tilt = obs[11];
  if (have_ && dt > 0.0) {
    rate_ += ((w - last_w_) / dt - rate_) * std::min(1.0, dt / 0.2);
    tilt_rate_ = (tilt - last_tilt_) / dt;
  }
  have_ = true;
  last_w_ = w;
  last_tilt_ = tilt;
  for (int i = 0; i < count_; ++i) {
    out[i] = which_[static_cast<std::size_t>(i)] == 0 ? rate_ : tilt_rate_;
  }
}

MlpPolicy::MlpPolicy(PolicyFile file)
    : file_(std::move(file)), features_(file_.features), in_(file_.obs_dim()) {
  buf_.reserve(file_.layers.size());
  for (const auto& l : file_.layers) buf_.emplace_back(Eigen::VectorXd::Zero(l.weight.rows()));
}

void MlpPolicy::reset() {
  features_.reset();
  feat_.fill(0.0);
}

const Eigen::VectorXd& MlpPolicy::forward(const PourObservation& obs) {
  const double c = file_.obs_clip;
  for (int i = 0; i < file_.obs_dim(); ++i) {
    const double v = i < PolicyFile::kObsDim
                         ? obs[static_cast<std::size_t>(i)]
                         : feat_[static_cast<std::size_t>(i - PolicyFile::kObsDim)];
    in_(i) = std::clamp((v - file_.obs_mean(i)) / file_.obs_std(i), -c, c);
  }
  return run();
}

const Eigen::VectorXd& MlpPolicy::forward_input(const double* input) {
  const double c = file_.obs_clip;
  for (int i = 0; i < file_.obs_dim(); ++i) {
    in_(i) = std::clamp((input[i] - file_.obs_mean(i)) / file_.obs_std(i), -c, c);
  }
  return run();
}

const Eigen::VectorXd& MlpPolicy::run() {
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

PourCommand MlpPolicy::act(const PourObservation& obs, double dt) {
  features_.update(obs, dt, feat_.data());
  const Eigen::VectorXd& y = forward(obs);
  PourCommand c;
  c.rotation_speed = std::clamp(y(0), -1.0, 1.0) * file_.action_scale(0);
  c.translation_speed = std::clamp(y(1), -1.0, 1.0) * file_.action_scale(1);
  return c;
}

}  // namespace sai::host::pour
