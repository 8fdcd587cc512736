#include "host/skill/recognizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sai::host::skill {

Result<SkillRecognizer> SkillRecognizer::create(std::span<const HsmmModel> models,
                                                double min_confidence, double duration_sigmas) {
  if (models.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "recognizer: no skill models given; train some with `sai-skills train`");
  }
  if (!(min_confidence > 0.0 && min_confidence < 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "recognizer: lambda_minconf must be in (0, 1), got " +
                          std::to_string(min_confidence));
  }
  SkillRecognizer r;
  r.min_confidence_ = min_confidence;
  r.dt_ = models.front().dt;
  const int pd = models.front().position_dim;
  for (const auto& m : models) {
    auto ok = m.validate();
    if (!ok) return std::unexpected(ok.error());
    if (m.position_dim != pd || std::abs(m.dt - r.dt_) > 1e-12) {
      return make_error(ErrorCode::kInvalidArgument,
                        "recognizer: skill '" + m.name +
                            "' has a different position_dim or dt than '" + models.front().name +
                            "'; train all skills from the same kind of data");
    }
    Skill s;
    s.name = m.name;
    s.gaussians = StateGaussians(m);
    s.priors = m.priors;
    s.transitions_t = m.transitions.transpose();
    s.duration_means = m.duration_means;
    const int k = m.states();
    s.begin.assign(k + 1, 0);
    for (int i = 0; i < k; ++i) {
      const double reach = m.duration_means(i) + duration_sigmas * m.duration_stddevs(i);
      const int d_i = std::max(1, static_cast<int>(std::ceil(reach)));
      s.begin[i + 1] = s.begin[i] + d_i;
    }
    const int total = s.begin[k];
    s.hazard = Eigen::VectorXd::Zero(total);
    for (int i = 0; i < k; ++i) {
      const bool final_state = m.transitions.row(i).sum() == 0.0;
      if (final_state) continue;  // stays until the end
      const int b0 = s.begin[i], d_i = s.begin[i + 1] - b0;
      Eigen::VectorXd p(d_i);
      for (int d = 0; d < d_i; ++d) {
        const double z = (d + 1 - m.duration_means(i)) / m.duration_stddevs(i);
        p(d) = std::exp(-0.5 * z * z);
      }
      p /= std::max(p.sum(), 1e-300);
      double survive = 1.0;
      for (int d = 0; d < d_i; ++d) {
        s.hazard(b0 + d) = survive > 1e-300 ? std::clamp(p(d) / survive, 0.0, 1.0) : 1.0;
        survive -= p(d);
      }
      s.hazard(b0 + d_i - 1) = 1.0;
    }
    s.stay = (1.0 - s.hazard.array()).matrix();
    s.alpha = Eigen::VectorXd::Zero(total);
    s.next = s.alpha;
    s.logb.resize(k);
    s.b.resize(k);
    s.leave.resize(k);
    s.enter.resize(k);
    r.skills_.push_back(std::move(s));
  }
  r.posterior_ = Eigen::VectorXd::Constant(r.skills(), 1.0 / r.skills());
  r.obs_.resize(2 * pd);
  r.first_.resize(pd);
  r.previous_.resize(pd);
  return r;
}

void SkillRecognizer::reset() {
  samples_ = 0;
  for (auto& s : skills_) {
    s.alpha.setZero();
    s.scale = 1.0;
    s.log_likelihood = 0.0;
  }
  posterior_.setConstant(1.0 / skills());
}

Result<void> SkillRecognizer::update(const Eigen::VectorXd& position) {
  const int pd = static_cast<int>(first_.size());
  if (position.size() != pd || !position.allFinite()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "recognizer: sample must be " + std::to_string(pd) +
                          " finite coordinates; dropped it");
  }
  if (samples_ == 0) {
    first_ = position;
    previous_ = position;
  }
  obs_.head(pd) = position - first_;
  obs_.tail(pd) = (position - previous_) / dt_;
  previous_ = position;
  constexpr double kNegInf = -std::numeric_limits<double>::infinity();
  for (auto& s : skills_) {
    if (s.log_likelihood == kNegInf) continue;
    s.gaussians.log_densities(obs_, s.logb);
    const double offset = s.logb.maxCoeff();
    s.b = (s.logb.array() - offset).exp();
    const int k = static_cast<int>(s.b.size());
    double* next = s.next.data();
    if (samples_ == 0) {
      s.next.setZero();
      for (int i = 0; i < k; ++i) next[s.begin[i]] = s.priors(i) * s.b(i);
    } else {
      // One pass per state: the probability of leaving it and the shift to the next duration
      // bucket (the last bucket means ">= D_i": final states stay there); then the entries.
      const double* alpha = s.alpha.data();
      const double* hazard = s.hazard.data();
      const double* stay = s.stay.data();
      for (int i = 0; i < k; ++i) {
        const int b0 = s.begin[i], last = s.begin[i + 1] - 1;
        const double bi = s.b(i) * s.scale;
        double leave = 0.0;
        next[b0] = 0.0;
        for (int j = b0; j < last; ++j) {
          leave += alpha[j] * hazard[j];
          next[j + 1] = alpha[j] * stay[j] * bi;
        }
        leave += alpha[last] * hazard[last];
        next[last] += alpha[last] * stay[last] * bi;
        s.leave(i) = leave * s.scale;
      }
      s.enter.noalias() = s.transitions_t * s.leave;
      for (int i = 0; i < k; ++i) next[s.begin[i]] += s.enter(i) * s.b(i);
    }
    const double c = s.next.sum();
    if (!(c > 0.0) || !std::isfinite(c)) {
      s.log_likelihood = kNegInf;
      continue;
    }
    s.alpha.swap(s.next);
    s.scale = 1.0 / c;
    s.log_likelihood += std::log(c) + offset;
  }
  ++samples_;
  double best = kNegInf;
  for (const auto& s : skills_) best = std::max(best, s.log_likelihood);
  if (best == kNegInf) {
    posterior_.setConstant(1.0 / skills());
    return {};
  }
  double sum = 0.0;
  for (int i = 0; i < skills(); ++i) {
    posterior_(i) = std::exp(skills_[i].log_likelihood - best);
    sum += posterior_(i);
  }
  posterior_ /= sum;
  return {};
}

int SkillRecognizer::best() const {
  int best = 0;
  posterior_.maxCoeff(&best);
  return best;
}

int SkillRecognizer::recognised() const {
  if (samples_ == 0) return -1;
  const int b = best();
  return posterior_(b) > min_confidence_ ? b : -1;
}

double SkillRecognizer::progress(int s) const {
  const auto& sk = skills_[s];
  const int k = static_cast<int>(sk.duration_means.size());
  const double total = sk.duration_means.sum();
  double elapsed = 0.0;
  double before = 0.0;
  for (int i = 0; i < k; ++i) {
    for (int j = sk.begin[i]; j < sk.begin[i + 1]; ++j) {
      elapsed += sk.alpha(j) * sk.scale *
                 (before + std::min<double>(j - sk.begin[i] + 1, sk.duration_means(i)));
    }
    before += sk.duration_means(i);
  }
  return std::clamp(elapsed / std::max(total, 1.0), 0.0, 1.0);
}

}  // namespace sai::host::skill
