// Online intention recognition among many HSMM skills (dissertation §5.3.1, issue 5 §1).
//
// Promises:
//  * One explicit-duration forward variable per skill, alpha(i, d) = P(state i entered d+1 samples
//    ago, o_1..o_t) scaled per sample; the scale factors are accumulated, so log_likelihood(s) is
//    log p(o_1..o_t | skill s) and comparable across skills (no renormalisation across skills).
//  * update() costs O(K * D_max + K^2) per skill and allocates nothing after construction.
//  * posterior(s) = softmax of the log-likelihoods (uniform prior over skills); recognised() is the
//    best skill once its posterior exceeds lambda_minconf, else -1.
//  * Samples are positions at the models' sample period dt; a NaN/Inf sample is rejected with an
//    error and leaves the state unchanged.
#pragma once

#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "host/skill/hsmm.hpp"
#include "shared/error.hpp"

namespace sai::host::skill {

class SkillRecognizer {
 public:
  // All models must share position_dim and dt. duration_sigmas bounds D_max = max(mu + n sigma).
  static Result<SkillRecognizer> create(std::span<const HsmmModel> models,
                                        double min_confidence = 0.9,
                                        double duration_sigmas = 3.0);

  void reset();
  Result<void> update(const Eigen::VectorXd& position);

  int skills() const { return static_cast<int>(skills_.size()); }
  const std::string& name(int s) const { return skills_[s].name; }
  double log_likelihood(int s) const { return skills_[s].log_likelihood; }
  double posterior(int s) const { return posterior_(s); }
  const Eigen::VectorXd& posteriors() const { return posterior_; }
  int best() const;
  int recognised() const;  // best skill if posterior > min_confidence, else -1
  long samples() const { return samples_; }
  // Expected fraction of skill s completed: sum over states of P(state) * (index + d / mu).
  double progress(int s) const;
  double min_confidence() const { return min_confidence_; }

 private:
  struct Skill {
    std::string name;
    StateGaussians gaussians;
    Eigen::VectorXd priors;
    Eigen::MatrixXd transitions_t;  // transposed, for enter = A^T * leave
    Eigen::MatrixXd hazard;         // K x D_max: P(leave after d+1 samples | stayed d)
    Eigen::VectorXd duration_means;
    Eigen::MatrixXd alpha;  // K x D_max
    Eigen::MatrixXd next;
    Eigen::VectorXd logb, b, leave, enter;
    double log_likelihood = 0.0;
  };
  std::vector<Skill> skills_;
  Eigen::VectorXd posterior_;
  Eigen::VectorXd obs_, first_, previous_;
  double dt_ = 0.01;
  double min_confidence_ = 0.9;
  long samples_ = 0;
};

}  // namespace sai::host::skill
