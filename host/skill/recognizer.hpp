// Online intention recognition among many HSMM skills (dissertation §5.3.1, issue 5 §1).
//
// Promises:
//  * One explicit-duration forward variable per skill, alpha(i, d) = P(state i entered d+1 samples
//    ago, o_1..o_t) scaled per sample; the scale factors are accumulated, so log_likelihood(s) is
//    log p(o_1..o_t | skill s) and comparable across skills (no renormalisation across skills).
//  * update() costs O(sum_i D_i + K^2) <= O(K * D_max + K^2) per skill (state i keeps
//    D_i = ceil(mu_i + n sigma_i) duration buckets) and allocates nothing after construction.
//  * Emissions are the models' StateGaussians (Gaussian, or Student-t when emission_dof > 0).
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
    // Duration buckets of state i are [begin[i], begin[i+1]) in the flat vectors below:
    // D_i = ceil(mu_i + n sigma_i) buckets (the last one means ">= D_i"), sum D_i <= K * D_max.
    std::vector<int> begin;
    Eigen::VectorXd hazard;  // P(leave after d+1 samples | stayed d); 0 for a final state
    Eigen::VectorXd stay;    // 1 - hazard
    Eigen::VectorXd duration_means;
    Eigen::VectorXd alpha;  // flat over (state, duration); the forward variable is alpha * scale
    double scale = 1.0;     // 1 / sum(alpha), applied lazily by the next update
    Eigen::VectorXd next;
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
