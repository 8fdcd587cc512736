#include "rt/nmpc/plan_check.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sai::rt::nmpc {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

PlanCheck::PlanCheck(const robot::ArmModel& arm, const NmpcParams& params,
                     std::span<const CapsuleGeom> capsules, std::span<const SelfPair> self_pairs,
                     const HorizonObstacles& obstacles)
    : arm_(arm),
      params_(params),
      capsules_(capsules),
      self_pairs_(self_pairs),
      obstacles_(obstacles),
      n_(arm.chain.dof()),
      samples_(params.ph * params.check_substeps + 1) {
  q_.resize(static_cast<std::size_t>(samples_));
}

bool PlanCheck::limits_ok(const hal::JointArray& q0, const hal::JointArray& q) const noexcept {
  const double half = 0.5 * params_.limit_margin;
  bool ok = true;
  for (int j = 0; j < n_; ++j) {
    const auto& lim = arm_.limits[static_cast<std::size_t>(j)];
    const double qj = q[static_cast<std::size_t>(j)];
    if (lim.continuous) continue;
    const double q0j = q0[static_cast<std::size_t>(j)];
    if ((qj > lim.pos_max - half && qj > q0j + 1e-9) ||
        (qj < lim.pos_min + half && qj < q0j - 1e-9)) {
      ok = false;
    }
  }
  return ok;
}

double PlanCheck::min_distance(const hal::JointArray& q, int s) noexcept {
  arm_.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(n_)), fk_);
  Eigen::Vector3d pr = Eigen::Vector3d::Zero();
  Eigen::Vector3d po = Eigen::Vector3d::Zero();
  double smin = kInf;
  for (const auto& c : capsules_) {
    const Eigen::Isometry3d tc = capsule_pose(fk_, c);
    for (int l = 0; l < obstacles_.count(); ++l) {
      const auto* og = obstacles_.geometry(l);
      const auto& to = obstacles_.pose(l, s);
      const double bound = sphere_bound(c.shape.get(), tc, og, to);
      if (bound > params_.th + 0.05) {
        smin = std::min(smin, bound);
        continue;
      }
      smin = std::min(smin, signed_distance(c.shape.get(), tc, og, to, pr, po));
    }
  }
  return smin;
}

bool PlanCheck::check(const hal::JointArray& q0, const double* u, double& min_sd) noexcept {
  min_sd = kInf;
  min_self_sd_ = kInf;
  for (int i = 0; i < n_ * params_.ch; ++i) {
    if (!std::isfinite(u[i])) return false;
  }
  // The commanded trajectory at check_substeps samples per model step.
  const int sub = params_.check_substeps;
  const double dts = params_.ts / sub;
  q_[0] = q0;
  for (int s = 1; s < samples_; ++s) {
    const int k = std::min((s - 1) / sub, params_.ch - 1);
    for (int j = 0; j < n_; ++j) {
      q_[static_cast<std::size_t>(s)][static_cast<std::size_t>(j)] =
          q_[static_cast<std::size_t>(s - 1)][static_cast<std::size_t>(j)] + dts * u[k * n_ + j];
    }
  }
  const double sd0 = min_distance(q_[0], 0);
  // min_distance left q_[0]'s FK in fk_.
  const double margin = arm_.self_collision.margin_m;
  const double self0 = min_self_distance(fk_, capsules_, self_pairs_, margin + 0.05);
  bool ok = true;
  for (int s = 1; s < samples_; ++s) {
    const auto& q = q_[static_cast<std::size_t>(s)];
    for (int j = 0; j < n_; ++j) {
      if (!std::isfinite(q[static_cast<std::size_t>(j)])) return false;
    }
    if (!limits_ok(q0, q)) ok = false;
    const double smin = min_distance(q, s);
    min_sd = std::min(min_sd, smin);
    if (smin < std::min(params_.th, sd0) - params_.check_tol) ok = false;
    if (!self_pairs_.empty()) {
      const double self_min = min_self_distance(fk_, capsules_, self_pairs_, margin + 0.05);
      min_self_sd_ = std::min(min_self_sd_, self_min);
      if (self_min < std::min(margin, self0) - params_.check_tol) ok = false;
    }
  }
  return ok;
}

}  // namespace sai::rt::nmpc
