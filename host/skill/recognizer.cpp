#include "host/skill/recognizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sai::host::skill {

Result<SkillRecognizer> SkillRecognizer::create(std::span<const HsmmModel> models,
                                                const RecognitionOptions& options) {
  if (models.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "recognizer: no skill models given; train some with `sai-skills train`");
  }
  if (!(options.min_confidence > 0.0 && options.min_confidence < 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "recognizer: lambda_minconf must be in (0, 1), got " +
                          std::to_string(options.min_confidence));
  }
  if (!(options.duration_sigmas > 0.0 && options.duration_sigmas < 100.0) ||
      !(options.template_sigma >= 0.0 && std::isfinite(options.template_sigma)) ||
      options.template_band < 0 || options.template_band > 1000 ||
      !(options.template_velocity_s >= 0.0 && std::isfinite(options.template_velocity_s)) ||
      !(options.template_memory_s >= 0.0 && std::isfinite(options.template_memory_s))) {
    return make_error(ErrorCode::kInvalidArgument,
                      "recognizer: need 0 < duration_sigmas < 100, template_sigma >= 0, "
                      "0 <= template_band <= 1000, template_velocity_s >= 0 and "
                      "template_memory_s >= 0");
  }
  const double duration_sigmas = options.duration_sigmas;
  SkillRecognizer r;
  r.min_confidence_ = options.min_confidence;
  r.band_ = options.template_band;
  if (options.template_sigma > 0.0) {
    r.template_weight_ = 1.0 / (2.0 * options.template_sigma * options.template_sigma);
  }
  r.dt_ = models.front().dt;
  r.discount_ =
      options.template_memory_s > 0.0 ? std::exp(-r.dt_ / options.template_memory_s) : 0.0;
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
    if (r.template_weight_ > 0.0) {
      if (m.templates.empty()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "recognizer: skill '" + m.name +
                              "' has no templates (a model file from before they were kept); "
                              "re-train it with `sai-skills train`, or set "
                              "recognition.template_sigma_cm: 0");
      }
      for (const auto& t : m.templates) {
        Eigen::MatrixXd f(2 * pd, t.rows());
        for (int j = 0; j < t.rows(); ++j) {
          f.col(j).head(pd) = t.row(j).transpose();
          f.col(j).tail(pd) = j == 0
                                  ? Eigen::VectorXd::Zero(pd)
                                  : Eigen::VectorXd(options.template_velocity_s *
                                                    (t.row(j) - t.row(j - 1)).transpose() / m.dt);
        }
        s.templates.push_back(std::move(f));
        s.dtw_rows.push_back(Eigen::VectorXd::Zero(2 * (2 * r.band_ + 1)));
      }
    }
    r.skills_.push_back(std::move(s));
  }
  r.posterior_ = Eigen::VectorXd::Constant(r.skills(), 1.0 / r.skills());
  r.feature_.resize(2 * pd);
  r.velocity_weight_ = options.template_velocity_s;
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
    s.template_cost = 0.0;
  }
  posterior_.setConstant(1.0 / skills());
}

// Row t = samples_ of each template's banded DTW: cells j in [c - W, c + W] of the template,
// c = min(t, L - 1); D(t, j) = |f - f_j|^2 + gamma min(D(t-1, j), D(t-1, j-1), D(t, j-1)),
// D(0, j) only from the left. The skill's cost is min over templates of D(t, c).
void SkillRecognizer::update_templates(Skill& s) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const int t = static_cast<int>(samples_);
  const int width = 2 * band_ + 1;
  const int dim = static_cast<int>(feature_.size());
  const double* f = feature_.data();
  double best = kInf;
  for (size_t n = 0; n < s.templates.size(); ++n) {
    const Eigen::MatrixXd& tmpl = s.templates[n];
    const int len = static_cast<int>(tmpl.cols());
    const int c = std::min(t, len - 1);
    const int lo = std::max(0, c - band_), hi = std::min(len - 1, c + band_);
    const int pc = std::min(t - 1, len - 1);
    const int plo = std::max(0, pc - band_), phi = std::min(len - 1, pc + band_);
    double* cur = s.dtw_rows[n].data() + (t % 2) * width;
    const double* prev = s.dtw_rows[n].data() + ((t + 1) % 2) * width;
    for (int j = lo; j <= hi; ++j) {
      const double* fj = tmpl.data() + static_cast<std::ptrdiff_t>(j) * dim;
      double cost = 0.0;
      for (int e = 0; e < dim; ++e) cost += (f[e] - fj[e]) * (f[e] - fj[e]);
      double from = j > lo ? cur[j - 1 - lo] : kInf;
      if (t == 0) {
        if (j == 0) from = 0.0;
      } else {
        if (j >= plo && j <= phi) from = std::min(from, prev[j - plo]);
        if (j - 1 >= plo && j - 1 <= phi) from = std::min(from, prev[j - 1 - plo]);
      }
      cur[j - lo] = from < kInf ? cost + discount_ * from : kInf;
    }
    best = std::min(best, cur[c - lo]);
  }
  s.template_cost = best;
}

double SkillRecognizer::score(int s) const {
  return skills_[s].log_likelihood - template_weight_ * skills_[s].template_cost;
}

Result<void> SkillRecognizer::update(const Eigen::VectorXd& position) {
  const int pd = static_cast<int>(first_.size());
  if (position.size() != pd || !position.allFinite()) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "recognizer: sample must be " + std::to_string(pd) + " finite coordinates; dropped it");
  }
  if (samples_ == 0) {
    first_ = position;
    previous_ = position;
  }
  obs_.head(pd) = position - first_;
  obs_.tail(pd) = (position - previous_) / dt_;
  previous_ = position;
  feature_.head(pd) = obs_.head(pd);
  feature_.tail(pd) = velocity_weight_ * obs_.tail(pd);
  constexpr double kNegInf = -std::numeric_limits<double>::infinity();
  for (auto& s : skills_) {
    if (s.log_likelihood == kNegInf) continue;
    if (template_weight_ > 0.0) update_templates(s);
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
  for (int i = 0; i < skills(); ++i) best = std::max(best, score(i));
  if (best == kNegInf) {
    posterior_.setConstant(1.0 / skills());
    return {};
  }
  double sum = 0.0;
  for (int i = 0; i < skills(); ++i) {
    posterior_(i) = std::exp(score(i) - best);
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
