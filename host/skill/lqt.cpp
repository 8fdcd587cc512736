#include "host/skill/lqt.hpp"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace sai::host::skill {

Result<LqtReference> skill_reference(const HsmmModel& model, double start_fraction) {
  auto ok = model.validate();
  if (!ok) return std::unexpected(ok.error());
  if (!(start_fraction >= 0.0 && start_fraction <= 1.0)) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "LQT reference: start_fraction must be in [0, 1], got " + std::to_string(start_fraction));
  }
  const int d = model.position_dim;
  std::vector<int> seq;
  for (int i = 0; i < model.states(); ++i) {
    const int n = std::max(1, static_cast<int>(std::lround(model.duration_means(i))));
    for (int j = 0; j < n; ++j) seq.push_back(i);
  }
  const int start = std::min(static_cast<int>(seq.size()) - 1,
                             static_cast<int>(std::lround(start_fraction * seq.size())));
  LqtReference ref;
  const int t_len = static_cast<int>(seq.size()) - start;
  ref.means.resize(t_len, 2 * d);
  std::vector<Eigen::MatrixXd> inv(model.states());
  for (int i = 0; i < model.states(); ++i) inv[i] = model.covariances[i].inverse();
  for (int t = 0; t < t_len; ++t) {
    const int s = seq[start + t];
    ref.means.row(t) = model.means[s].transpose();
    ref.means.row(t).head(d) += model.origin.transpose();
    ref.precisions.push_back(inv[s]);
  }
  return ref;
}

Result<Eigen::MatrixXd> lqt_track(const LqtReference& reference, const Eigen::VectorXd& x0,
                                  double dt, double control_weight) {
  const int t_len = static_cast<int>(reference.means.rows());
  const int n = static_cast<int>(reference.means.cols());
  const int d = n / 2;
  if (t_len < 1 || n % 2 != 0 || static_cast<int>(reference.precisions.size()) != t_len) {
    return make_error(ErrorCode::kInvalidArgument,
                      "LQT: the reference needs at least one step and one precision per step");
  }
  if (x0.size() != n || !x0.allFinite()) {
    return make_error(ErrorCode::kInvalidArgument, "LQT: the start state must be " +
                                                       std::to_string(n) +
                                                       " finite numbers [position, velocity]");
  }
  if (!(dt > 0.0) || !(control_weight > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "LQT: dt and the control weight r must be positive");
  }
  Eigen::MatrixXd a = Eigen::MatrixXd::Identity(n, n);
  a.topRightCorner(d, d) = dt * Eigen::MatrixXd::Identity(d, d);
  Eigen::MatrixXd b(n, d);
  b.topRows(d) = 0.5 * dt * dt * Eigen::MatrixXd::Identity(d, d);
  b.bottomRows(d) = dt * Eigen::MatrixXd::Identity(d, d);
  const Eigen::MatrixXd r = control_weight * Eigen::MatrixXd::Identity(d, d);

  std::vector<Eigen::MatrixXd> gain(t_len);  // K_t
  std::vector<Eigen::VectorXd> feed(t_len);  // k_t
  Eigen::MatrixXd p = reference.precisions[t_len - 1];
  Eigen::VectorXd pv = p * reference.means.row(t_len - 1).transpose();
  for (int t = t_len - 2; t >= 0; --t) {
    const Eigen::MatrixXd s = r + b.transpose() * p * b;
    Eigen::LLT<Eigen::MatrixXd> llt(s);
    gain[t] = llt.solve(b.transpose() * p * a);
    feed[t] = llt.solve(b.transpose() * pv);
    const Eigen::MatrixXd closed = a - b * gain[t];
    const Eigen::MatrixXd& q = reference.precisions[t];
    Eigen::MatrixXd pn = q + a.transpose() * p * closed;
    p = 0.5 * (pn + pn.transpose());
    pv = q * reference.means.row(t).transpose() + closed.transpose() * pv;
  }
  Eigen::MatrixXd xs(t_len, n);
  Eigen::VectorXd x = x0;
  xs.row(0) = x.transpose();
  for (int t = 0; t + 1 < t_len; ++t) {
    const Eigen::VectorXd u = -gain[t] * x + feed[t];
    x = a * x + b * u;
    xs.row(t + 1) = x.transpose();
  }
  if (!xs.allFinite()) {
    return make_error(ErrorCode::kInternal,
                      "LQT: the reproduction is not finite; check the model's covariances");
  }
  return xs;
}

Result<Trajectory> reproduce_skill(const HsmmModel& model, const Eigen::VectorXd& x0,
                                   double start_fraction, double control_weight) {
  auto ref = skill_reference(model, start_fraction);
  if (!ref) return std::unexpected(ref.error());
  auto xs = lqt_track(*ref, x0, model.dt, control_weight);
  if (!xs) return std::unexpected(xs.error());
  return Trajectory(xs->leftCols(model.position_dim));
}

}  // namespace sai::host::skill
