#include "host/skill/hsmm.hpp"

#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace sai::host::skill {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)

bool all_finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

// Equal-time segmentation of every demo into K pieces (left-right initialisation).
// psi / n0: the covariance prior, Sigma = (S + psi) / (N + n0).
void init_left_right(const std::vector<Eigen::MatrixXd>& obs, int k, const Eigen::MatrixXd& psi,
                     double n0, HsmmModel& m) {
  const int dim = static_cast<int>(obs.front().cols());
  m.means.assign(k, Eigen::VectorXd::Zero(dim));
  m.covariances.assign(k, Eigen::MatrixXd::Zero(dim, dim));
  std::vector<double> count(k, 0.0);
  double mean_len = 0.0;
  for (const auto& o : obs) {
    const int t_len = static_cast<int>(o.rows());
    mean_len += t_len;
    for (int t = 0; t < t_len; ++t) {
      const int s = std::min(k - 1, t * k / t_len);
      m.means[s] += o.row(t).transpose();
      count[s] += 1.0;
    }
  }
  mean_len /= static_cast<double>(obs.size());
  for (int s = 0; s < k; ++s) m.means[s] /= std::max(count[s], 1.0);
  for (const auto& o : obs) {
    const int t_len = static_cast<int>(o.rows());
    for (int t = 0; t < t_len; ++t) {
      const int s = std::min(k - 1, t * k / t_len);
      const Eigen::VectorXd d = o.row(t).transpose() - m.means[s];
      m.covariances[s] += d * d.transpose();
    }
  }
  for (int s = 0; s < k; ++s) {
    m.covariances[s] = (m.covariances[s] + psi) / (std::max(count[s], 1.0) + n0);
  }
  m.priors = Eigen::VectorXd::Zero(k);
  m.priors(0) = 1.0;
  const double stay = std::max(0.0, 1.0 - static_cast<double>(k) / mean_len);
  m.transitions = Eigen::MatrixXd::Zero(k, k);  // HMM transitions with self-loops during EM
  for (int s = 0; s < k; ++s) {
    if (s + 1 < k) {
      m.transitions(s, s) = stay;
      m.transitions(s, s + 1) = 1.0 - stay;
    } else {
      m.transitions(s, s) = 1.0;
    }
  }
}

// Scaled forward-backward for one sequence. Returns log p(O) and fills gamma (T x K) and
// accumulates xi (K x K).
double forward_backward(const Eigen::MatrixXd& logb, const HsmmModel& m, Eigen::MatrixXd& gamma,
                        Eigen::MatrixXd& xi_sum) {
  const int t_len = static_cast<int>(logb.rows());
  const int k = static_cast<int>(logb.cols());
  Eigen::MatrixXd b(t_len, k);
  Eigen::VectorXd offset(t_len);
  for (int t = 0; t < t_len; ++t) {
    offset(t) = logb.row(t).maxCoeff();
    b.row(t) = (logb.row(t).array() - offset(t)).exp().max(1e-300);
  }
  Eigen::MatrixXd alpha(t_len, k), beta(t_len, k);
  Eigen::VectorXd c(t_len);
  double ll = 0.0;
  for (int t = 0; t < t_len; ++t) {
    if (t == 0) {
      alpha.row(0) = m.priors.transpose().array() * b.row(0).array();
    } else {
      alpha.row(t) = (alpha.row(t - 1) * m.transitions).array() * b.row(t).array();
    }
    c(t) = alpha.row(t).sum();
    if (!(c(t) > 0.0)) c(t) = 1e-300;
    alpha.row(t) /= c(t);
    ll += std::log(c(t)) + offset(t);
  }
  beta.row(t_len - 1).setOnes();
  for (int t = t_len - 2; t >= 0; --t) {
    const Eigen::RowVectorXd bb = beta.row(t + 1).array() * b.row(t + 1).array();
    beta.row(t) = (m.transitions * bb.transpose()).transpose() / c(t + 1);
    const Eigen::MatrixXd xi =
        (alpha.row(t).transpose() * bb).cwiseProduct(m.transitions) / c(t + 1);
    xi_sum += xi;
  }
  gamma = alpha.cwiseProduct(beta);
  for (int t = 0; t < t_len; ++t) {
    const double s = gamma.row(t).sum();
    if (s > 0.0) gamma.row(t) /= s;
  }
  return ll;
}

// |L^{-1} (x - mu)|^2 for a column-major lower-triangular L^{-1}; D > 0 fixes the dimension.
template <int D>
double mahalanobis2(const double* li, const double* mu, const double* x, int dim = D,
                    double* diff = nullptr) {
  double fixed[D > 0 ? D : 1];
  if constexpr (D > 0) diff = fixed;
  const int n = D > 0 ? D : dim;
  for (int r = 0; r < n; ++r) diff[r] = x[r] - mu[r];
  double m2 = 0.0;
  for (int r = 0; r < n; ++r) {
    double y = 0.0;
    for (int c = 0; c <= r; ++c) y += li[c * n + r] * diff[c];
    m2 += y * y;
  }
  return m2;
}

}  // namespace

Result<void> HsmmModel::validate() const {
  auto bad = [&](const std::string& field, const std::string& what) -> Result<void> {
    return make_error(ErrorCode::kInvalidArgument,
                      "HSMM '" + name + "': " + field + ": " + what + "; re-train the model");
  };
  if (position_dim != 2 && position_dim != 3) {
    return bad("position_dim", "must be 2 or 3, got " + std::to_string(position_dim));
  }
  if (!(dt > 0.0) || !std::isfinite(dt)) return bad("dt", "must be a positive number");
  const int k = states();
  const int dim = observation_dim();
  if (k < 1) return bad("states", "must be at least 1");
  if (origin.size() != position_dim || !origin.allFinite()) {
    return bad("origin", "must hold " + std::to_string(position_dim) + " finite numbers");
  }
  if (!priors.allFinite() || (priors.array() < 0.0).any() || std::abs(priors.sum() - 1.0) > 1e-6) {
    return bad("priors", "must be non-negative and sum to 1");
  }
  if (transitions.rows() != k || transitions.cols() != k || !transitions.allFinite() ||
      (transitions.array() < 0.0).any()) {
    return bad("transitions",
               "must be a non-negative " + std::to_string(k) + "x" + std::to_string(k) + " matrix");
  }
  for (int i = 0; i < k; ++i) {
    const double s = transitions.row(i).sum();
    if (s != 0.0 && std::abs(s - 1.0) > 1e-6) {
      return bad("transitions[" + std::to_string(i) + "]",
                 "row must sum to 1 (or 0 for a final state)");
    }
    if (transitions(i, i) != 0.0) {
      return bad("transitions[" + std::to_string(i) + "]",
                 "diagonal must be 0 (durations are explicit)");
    }
  }
  if (static_cast<int>(means.size()) != k || static_cast<int>(covariances.size()) != k) {
    return bad("means/covariances", "need one per state");
  }
  for (int i = 0; i < k; ++i) {
    if (means[i].size() != dim || !means[i].allFinite()) {
      return bad("means[" + std::to_string(i) + "]",
                 "must hold " + std::to_string(dim) + " finite numbers");
    }
    const auto& c = covariances[i];
    if (c.rows() != dim || c.cols() != dim || !c.allFinite() || !c.isApprox(c.transpose(), 1e-9) ||
        Eigen::LLT<Eigen::MatrixXd>(c).info() != Eigen::Success) {
      return bad("covariances[" + std::to_string(i) + "]", "must be symmetric positive definite");
    }
  }
  if (duration_means.size() != k || duration_stddevs.size() != k || !duration_means.allFinite() ||
      !duration_stddevs.allFinite() || (duration_means.array() <= 0.0).any() ||
      (duration_stddevs.array() <= 0.0).any()) {
    return bad("durations", "need K positive finite duration means and stddevs");
  }
  if (!(emission_dof >= 0.0) || !std::isfinite(emission_dof)) {
    return bad("emission_dof", "must be 0 (Gaussian) or a positive number of degrees of freedom");
  }
  for (size_t n = 0; n < templates.size(); ++n) {
    const auto& t = templates[n];
    if (t.rows() < 1 || t.cols() != position_dim || !t.allFinite()) {
      return bad(
          "templates[" + std::to_string(n) + "]",
          "must be a non-empty list of finite " + std::to_string(position_dim) + "-D points");
    }
  }
  return {};
}

Eigen::MatrixXd observation_sequence(const Trajectory& positions, double dt) {
  const int t_len = static_cast<int>(positions.rows());
  const int d = static_cast<int>(positions.cols());
  Eigen::MatrixXd obs(t_len, 2 * d);
  for (int t = 0; t < t_len; ++t) {
    obs.row(t).head(d) = positions.row(t) - positions.row(0);
    if (t == 0) {
      obs.row(t).tail(d).setZero();
    } else {
      obs.row(t).tail(d) = (positions.row(t) - positions.row(t - 1)) / dt;
    }
  }
  return obs;
}

StateGaussians::StateGaussians(const HsmmModel& model) {
  const int dim = model.observation_dim();
  for (int i = 0; i < model.states(); ++i) {
    Eigen::LLT<Eigen::MatrixXd> llt(model.covariances[i]);
    const Eigen::MatrixXd l = llt.matrixL();
    inv_chol_.push_back(
        l.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(dim, dim)));
    means_.push_back(model.means[i]);
    log_norm_.push_back(-0.5 * (dim * kLog2Pi) - l.diagonal().array().log().sum());
  }
  dof_ = model.emission_dof;
  if (dof_ > 0.0) {
    // log Gamma((nu + D) / 2) - log Gamma(nu / 2) - D / 2 log(nu pi) - log |L|
    const double nu = dof_;
    for (int i = 0; i < model.states(); ++i) {
      log_norm_[i] += 0.5 * dim * kLog2Pi + std::lgamma(0.5 * (nu + dim)) - std::lgamma(0.5 * nu) -
                      0.5 * dim * std::log(nu * std::numbers::pi);
    }
  }
  work_.resize(dim);
}

void StateGaussians::log_densities(const Eigen::VectorXd& x, Eigen::VectorXd& out) const {
  out.resize(states());
  const int dim = static_cast<int>(work_.size());
  for (int i = 0; i < states(); ++i) {
    // m2 = |L^{-1} (x - mu)|^2 with the lower-triangular L^{-1} (column-major), no temporaries;
    // the 2-D case (dim 4) has fixed-size loops.
    const double m2 = dim == 4 ? mahalanobis2<4>(inv_chol_[i].data(), means_[i].data(), x.data())
                               : mahalanobis2<0>(inv_chol_[i].data(), means_[i].data(), x.data(),
                                                 dim, work_.data());
    if (dof_ > 0.0) {
      out(i) = log_norm_[i] - 0.5 * (dof_ + static_cast<double>(dim)) * std::log1p(m2 / dof_);
    } else {
      out(i) = log_norm_[i] - 0.5 * m2;
    }
  }
}

Result<HsmmModel> train_hsmm(const std::string& name, const std::vector<Trajectory>& demos,
                             double dt, const HsmmTrainOptions& options, HsmmTrainReport* report) {
  const int k = options.states;
  if (k < 1 || k > 50) {
    return make_error(ErrorCode::kInvalidArgument,
                      "skill '" + name + "': --states must be in 1..50, got " + std::to_string(k));
  }
  if (!(dt > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "skill '" + name + "': dt must be positive");
  }
  if (demos.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "skill '" + name + "': no demonstrations; give at least one");
  }
  const int d = static_cast<int>(demos.front().cols());
  if (d != 2 && d != 3) {
    return make_error(ErrorCode::kInvalidArgument,
                      "skill '" + name + "': demonstrations must be 2-D or 3-D, got " +
                          std::to_string(d) + " columns");
  }
  std::vector<Eigen::MatrixXd> obs;
  HsmmModel m;
  m.name = name;
  m.position_dim = d;
  m.dt = dt;
  m.origin = Eigen::VectorXd::Zero(d);
  for (size_t n = 0; n < demos.size(); ++n) {
    const auto& demo = demos[n];
    if (demo.cols() != d || demo.rows() < 2 * k || !all_finite(demo)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "skill '" + name + "': demonstration " + std::to_string(n) + " must have " +
                            std::to_string(d) + " finite columns and at least " +
                            std::to_string(2 * k) + " samples (has " + std::to_string(demo.rows()) +
                            ")");
    }
    obs.push_back(observation_sequence(demo, dt));
    m.origin += demo.row(0).transpose() / static_cast<double>(demos.size());
    m.templates.push_back(demo.rowwise() - demo.row(0));
  }
  const int dim = 2 * d;
  if (!(options.covariance_prior >= 0.0) || !(options.shrinkage_count >= 0.0) ||
      !(options.shrinkage_scale > 0.0) || !(options.emission_dof >= 0.0) ||
      !std::isfinite(options.shrinkage_count + options.shrinkage_scale + options.emission_dof)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "skill '" + name +
                          "': need covariance_prior >= 0, shrinkage_count >= 0, shrinkage_scale > "
                          "0 and emission_dof >= 0");
  }
  // Covariance prior psi = eps I + n0 Sigma0, Sigma0 = scale * diag(variance of all samples).
  const double n0 = options.shrinkage_count;
  Eigen::MatrixXd psi = options.covariance_prior * Eigen::MatrixXd::Identity(dim, dim);
  if (n0 > 0.0) {
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(dim), sq = Eigen::VectorXd::Zero(dim);
    double count = 0.0;
    for (const auto& o : obs) {
      sum += o.colwise().sum().transpose();
      sq += o.array().square().colwise().sum().matrix().transpose();
      count += static_cast<double>(o.rows());
    }
    const Eigen::VectorXd var = (sq / count - (sum / count).cwiseAbs2()).cwiseMax(1e-12);
    psi.diagonal() += n0 * options.shrinkage_scale * var;
  }
  init_left_right(obs, k, psi, n0, m);

  HsmmTrainReport local;
  HsmmTrainReport& rep = report ? *report : local;
  rep = {};
  std::vector<Eigen::MatrixXd> gammas(obs.size());
  double prev = -std::numeric_limits<double>::infinity();
  for (int iter = 0; iter < options.max_iterations; ++iter) {
    StateGaussians g(m);
    Eigen::MatrixXd xi_sum = Eigen::MatrixXd::Zero(k, k);
    double ll = 0.0;
    Eigen::VectorXd lb;
    for (size_t n = 0; n < obs.size(); ++n) {
      Eigen::MatrixXd logb(obs[n].rows(), k);
      for (int t = 0; t < obs[n].rows(); ++t) {
        g.log_densities(obs[n].row(t).transpose(), lb);
        logb.row(t) = lb.transpose();
      }
      ll += forward_backward(logb, m, gammas[n], xi_sum);
    }
    // log prior: -1/2 (tr(psi Sigma^-1) + n0 log|Sigma|) per state
    double penalty = 0.0;
    for (int s = 0; s < k; ++s) {
      Eigen::LLT<Eigen::MatrixXd> llt(m.covariances[s]);
      penalty += (psi * llt.solve(Eigen::MatrixXd::Identity(dim, dim))).trace();
      if (n0 > 0.0) {
        penalty += n0 * 2.0 * Eigen::MatrixXd(llt.matrixL()).diagonal().array().log().sum();
      }
    }
    const double objective = ll - 0.5 * penalty;
    rep.objective.push_back(objective);
    rep.iterations = iter + 1;
    if (!std::isfinite(objective)) {
      return make_error(ErrorCode::kInternal,
                        "skill '" + name +
                            "': EM objective became non-finite; check the "
                            "demonstrations for repeated or constant samples");
    }
    if (iter > 0 && std::abs(objective - prev) <= options.tolerance * std::abs(prev)) {
      rep.converged = true;
      break;
    }
    prev = objective;
    // M-step.
    m.priors.setZero();
    for (const auto& gm : gammas) m.priors += gm.row(0).transpose();
    m.priors /= m.priors.sum();
    for (int i = 0; i < k; ++i) {
      const double row = xi_sum.row(i).sum();
      if (row > 0.0) m.transitions.row(i) = xi_sum.row(i) / row;
    }
    for (int s = 0; s < k; ++s) {
      double nk = 0.0;
      Eigen::VectorXd mu = Eigen::VectorXd::Zero(dim);
      for (size_t n = 0; n < obs.size(); ++n) {
        nk += gammas[n].col(s).sum();
        mu += obs[n].transpose() * gammas[n].col(s);
      }
      if (nk < 1e-8) continue;  // empty state keeps its parameters
      mu /= nk;
      Eigen::MatrixXd cov = psi;
      for (size_t n = 0; n < obs.size(); ++n) {
        const Eigen::MatrixXd c = obs[n].rowwise() - mu.transpose();
        cov += c.transpose() * gammas[n].col(s).asDiagonal() * c;
      }
      m.means[s] = mu;
      m.covariances[s] = 0.5 * (cov + cov.transpose()) / (nk + n0);
    }
  }
  // Durations from the expected state occupancy per demonstration.
  m.duration_means = Eigen::VectorXd::Zero(k);
  m.duration_stddevs = Eigen::VectorXd::Zero(k);
  {
    StateGaussians g(m);
    Eigen::MatrixXd xi_sum = Eigen::MatrixXd::Zero(k, k);
    Eigen::VectorXd lb;
    Eigen::MatrixXd occ(obs.size(), k);
    for (size_t n = 0; n < obs.size(); ++n) {
      Eigen::MatrixXd logb(obs[n].rows(), k);
      for (int t = 0; t < obs[n].rows(); ++t) {
        g.log_densities(obs[n].row(t).transpose(), lb);
        logb.row(t) = lb.transpose();
      }
      forward_backward(logb, m, gammas[n], xi_sum);
      occ.row(n) = gammas[n].colwise().sum();
    }
    for (int s = 0; s < k; ++s) {
      const double mu = occ.col(s).mean();
      const double var = (occ.col(s).array() - mu).square().mean();
      m.duration_means(s) = std::max(mu, 1.0);
      m.duration_stddevs(s) = std::max(std::sqrt(var), options.min_duration_stddev);
    }
  }
  // Explicit-duration transitions: drop self-loops, renormalise; a state with no exit is final.
  for (int i = 0; i < k; ++i) {
    m.transitions(i, i) = 0.0;
    const double s = m.transitions.row(i).sum();
    if (s > 1e-12) {
      m.transitions.row(i) /= s;
    } else {
      m.transitions.row(i).setZero();
    }
  }
  m.emission_dof = options.emission_dof;
  auto ok = m.validate();
  if (!ok) return std::unexpected(ok.error());
  return m;
}

}  // namespace sai::host::skill
