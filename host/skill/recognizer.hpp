// Online intention recognition among many HSMM skills (dissertation §5.3.1, issue 5 §1).
//
// Promises:
//  * One explicit-duration forward variable per skill, alpha(i, d) = P(state i entered d+1 samples
//    ago, o_1..o_t) scaled per sample; the scale factors are accumulated, so log_likelihood(s) is
//    log p(o_1..o_t | skill s) and comparable across skills (no renormalisation across skills).
//  * update() costs O(sum_i D_i + K^2) <= O(K * D_max + K^2) per skill (state i keeps
//    D_i = ceil(mu_i + n sigma_i) duration buckets) and allocates nothing after construction.
//  * Emissions are the models' StateGaussians (Gaussian, or Student-t when emission_dof > 0).
//  * Nearest-demonstration term (RecognitionOptions::template_sigma > 0): every skill also keeps
//  its
//    training demonstrations (HsmmModel::templates). Per template, a banded dynamic time warping
//    (DTW) cost C_n(t) of the operator's features f = [p - p_0, tau v] against the template's,
//    ending at the template's own sample t (the operator's elapsed time; the band keeps the warp
//    within +-W samples of it). Older cells are discounted by gamma = exp(-dt / memory) per
//    sample: C_n(t) = |f_t - f_j|^2 + gamma min(predecessors), so C weighs the last ~memory
//    seconds (memory 0: the current sample against the template's at the same time).
//    score(s) = log_likelihood(s) - min_n C_n(t) / (2 sigma^2): a nearest-neighbour likelihood
//    with an isotropic sigma, multiplied with the HSMM's. It adds the shape detail and the
//    drawing styles that K Gaussian states average out (docs/skills.md).
//    O(N_s (2W + 1)) more per skill and sample, N_s its templates.
//  * posterior(s) = softmax of the scores (uniform prior over skills); recognised() is the best
//    skill once its posterior exceeds lambda_minconf, else -1.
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

// Config section `recognition:` (config/skills/skill_cpd.yaml).
struct RecognitionOptions {
  double min_confidence = 0.9;   // lambda_minconf
  double duration_sigmas = 3.0;  // state i keeps D_i = ceil(mu_i + n sigma_i) duration buckets
  // Nearest-demonstration term: sigma [position units] of its isotropic likelihood (0 = HSMM
  // only), the DTW band half width W [samples], tau [s], the weight of velocity in f, and the
  // memory [s] of the discounted DTW cost.
  double template_sigma = 0.2;
  int template_band = 10;
  double template_velocity_s = 0.2;
  double template_memory_s = 0.05;
};

class SkillRecognizer {
 public:
  // All models must share position_dim and dt; with template_sigma > 0 every model needs
  // templates (re-train older model files).
  static Result<SkillRecognizer> create(std::span<const HsmmModel> models,
                                        const RecognitionOptions& options = {});

  void reset();
  Result<void> update(const Eigen::VectorXd& position);

  int skills() const { return static_cast<int>(skills_.size()); }
  const std::string& name(int s) const { return skills_[s].name; }
  double log_likelihood(int s) const { return skills_[s].log_likelihood; }  // the HSMM's
  double template_cost(int s) const { return skills_[s].template_cost; }    // min_n C_n(t)
  double score(int s) const;  // what the posterior is a softmax of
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
    // Templates: features (2 pd) x L_n, column j = [p_j, tau v_j]; the DTW rows of the previous
    // and the current sample, 2W + 1 cells each, ping-ponged by the sample's parity.
    std::vector<Eigen::MatrixXd> templates;
    std::vector<Eigen::VectorXd> dtw_rows;
    double template_cost = 0.0;
  };
  void update_templates(Skill& s);

  std::vector<Skill> skills_;
  Eigen::VectorXd posterior_;
  Eigen::VectorXd obs_, first_, previous_, feature_;
  double dt_ = 0.01;
  double min_confidence_ = 0.9;
  double template_weight_ = 0.0;  // 1 / (2 sigma^2), 0 = off
  int band_ = 10;
  double velocity_weight_ = 0.0;  // tau [s], set by create()
  double discount_ = 1.0;         // gamma = exp(-dt / memory), set by create()
  long samples_ = 0;
};

}  // namespace sai::host::skill
