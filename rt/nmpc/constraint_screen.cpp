#include "rt/nmpc/constraint_screen.hpp"

#include <algorithm>
#include <limits>

#include "rt/nmpc/shooting.hpp"

namespace sai::rt::nmpc {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

ConstraintScreen::ConstraintScreen(const robot::ArmModel& arm, const NmpcParams& params,
                                   std::span<const CapsuleGeom> capsules,
                                   std::span<const SelfPair> self_pairs)
    : arm_(arm),
      params_(params),
      capsules_(capsules),
      self_pairs_(self_pairs),
      self_th_eff_(arm.self_collision.margin_m + params.inner_margin),
      n_(arm.chain.dof()) {
  // self_pairs are in a-major order (make_self_pairs): index them by body.
  self_begin_.assign(capsules.size() + 1, 0);
  std::size_t sp = 0;
  for (std::size_t k = 0; k <= capsules.size(); ++k) {
    while (sp < self_pairs.size() && static_cast<std::size_t>(self_pairs[sp].a) < k) ++sp;
    self_begin_[k] = static_cast<int>(sp);
  }
  step_group_begin_.resize(static_cast<std::size_t>(params_.ph + 2));
  const std::size_t max_lin = static_cast<std::size_t>(2 * n_ * (params_.ph + params_.ch));
  lin_.reserve(max_lin);
  max_m_ = params_.max_constraints + static_cast<int>(max_lin);
  q_.resize(static_cast<std::size_t>(params_.ph + 1));
  extra_q_.resize(static_cast<std::size_t>(params_.ph + 1));
}

void ConstraintScreen::reserve(int max_obstacles) {
  const std::size_t max_pairs =
      static_cast<std::size_t>(params_.ph) *
      (capsules_.size() * static_cast<std::size_t>(max_obstacles) + self_pairs_.size());
  pairs_.reserve(max_pairs);
  groups_.reserve(max_pairs);
  if (group_slack_.size() < max_pairs + 1) group_slack_.assign(max_pairs + 1, 0.0);
}

void ConstraintScreen::screen(const hal::JointArray& q0, const double* guess, const double* extra,
                              const HorizonObstacles& obstacles, double th_eff) noexcept {
  const int ph = params_.ph;
  if (extra != nullptr) {
    shooting_rollout(q0, extra, n_, ph, params_.ch, params_.ts, extra_q_);
  }
  shooting_rollout(q0, guess, n_, ph, params_.ch, params_.ts, q_);
  pairs_.clear();
  groups_.clear();
  self_groups_ = 0;
  const double keep = th_eff + params_.screen_margin;
  const double keep_self = self_th_eff_ + params_.screen_margin;
  const int nk = static_cast<int>(capsules_.size());
  const int nobs = obstacles.count();
  Eigen::Vector3d pr = Eigen::Vector3d::Zero();
  Eigen::Vector3d po = Eigen::Vector3d::Zero();
  // Adds a pair with its slack (sd - threshold) to the current or a new group.
  auto add = [&](int i, int k, int obstacle, double slack) {
    const bool new_group =
        groups_.empty() || groups_.back().step != i || params_.aggregation == Aggregation::kPair ||
        (params_.aggregation == Aggregation::kCapsule && pairs_.back().capsule != k);
    if (new_group) {
      groups_.push_back(Group{i, static_cast<int>(pairs_.size()), 0});
      group_slack_[groups_.size() - 1] = slack;
    } else {
      group_slack_[groups_.size() - 1] = std::min(group_slack_[groups_.size() - 1], slack);
    }
    pairs_.push_back(Pair{k, obstacle});
    ++groups_.back().count;
  };
  // Candidate groups with their min slack.
  for (int i = 1; i <= ph; ++i) {
    const auto& q = q_[static_cast<std::size_t>(i)];
    arm_.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(n_)), fk_);
    if (extra != nullptr) {
      const auto& qe = extra_q_[static_cast<std::size_t>(i)];
      arm_.chain.forward(std::span<const double>(qe.data(), static_cast<std::size_t>(n_)),
                         extra_fk_);
    }
    const int s = i * params_.check_substeps;
    for (int k = 0; k < nk; ++k) {
      const auto& c = capsules_[static_cast<std::size_t>(k)];
      const Eigen::Isometry3d tc = capsule_pose(fk_, c);
      for (int l = 0; l < nobs; ++l) {
        const auto* og = obstacles.geometry(l);
        const auto& to = obstacles.pose(l, s);
        double sd = sphere_bound(c.shape.get(), tc, og, to) > keep
                        ? kInf
                        : signed_distance(c.shape.get(), tc, og, to, pr, po);
        if (extra != nullptr && sd > keep) {
          const Eigen::Isometry3d te = capsule_pose(extra_fk_, c);
          if (sphere_bound(c.shape.get(), te, og, to) <= keep) {
            sd = std::min(sd, signed_distance(c.shape.get(), te, og, to, pr, po));
          }
        }
        if (sd > keep) continue;
        add(i, k, l, sd - th_eff);
      }
      for (int sp = self_begin_[static_cast<std::size_t>(k)];
           sp < self_begin_[static_cast<std::size_t>(k + 1)]; ++sp) {
        const int b = self_pairs_[static_cast<std::size_t>(sp)].b;
        const auto& cb = capsules_[static_cast<std::size_t>(b)];
        const Eigen::Isometry3d tb = capsule_pose(fk_, cb);
        double sd = sphere_bound(c.shape.get(), tc, cb.shape.get(), tb) > keep_self
                        ? kInf
                        : signed_distance(c.shape.get(), tc, cb.shape.get(), tb, pr, po);
        if (extra != nullptr && sd > keep_self) {
          const Eigen::Isometry3d te = capsule_pose(extra_fk_, c);
          const Eigen::Isometry3d tbe = capsule_pose(extra_fk_, cb);
          if (sphere_bound(c.shape.get(), te, cb.shape.get(), tbe) <= keep_self) {
            sd = std::min(sd, signed_distance(c.shape.get(), te, cb.shape.get(), tbe, pr, po));
          }
        }
        if (sd > keep_self) continue;
        add(i, k, -1 - b, sd - self_th_eff_);
      }
    }
  }
  // Too many groups: keep the max_constraints with the least slack (in step order), by bisection
  // on the slack threshold (no allocation, no sort).
  const int ng = static_cast<int>(groups_.size());
  if (ng > params_.max_constraints) {
    double lo = -1e9;
    double hi = params_.screen_margin;
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (lo + hi);
      int cnt = 0;
      for (int g = 0; g < ng; ++g) cnt += group_slack_[static_cast<std::size_t>(g)] <= mid ? 1 : 0;
      if (cnt > params_.max_constraints)
        hi = mid;
      else
        lo = mid;
    }
    int out = 0;
    for (int g = 0; g < ng; ++g) {
      if (group_slack_[static_cast<std::size_t>(g)] <= lo && out < params_.max_constraints) {
        groups_[static_cast<std::size_t>(out++)] = groups_[static_cast<std::size_t>(g)];
      }
    }
    groups_.resize(static_cast<std::size_t>(out));
  }
  for (const auto& grp : groups_) {
    for (int p = grp.first; p < grp.first + grp.count; ++p) {
      if (pairs_[static_cast<std::size_t>(p)].self()) {
        ++self_groups_;
        break;
      }
    }
  }
  // Step index ranges.
  std::size_t g = 0;
  for (int i = 0; i <= ph + 1; ++i) {
    while (g < groups_.size() && groups_[g].step < i) ++g;
    step_group_begin_[static_cast<std::size_t>(i)] = static_cast<int>(g);
  }
  // Linear constraints.
  lin_.clear();
  for (int i = 1; i <= ph; ++i) {
    for (int j = 0; j < n_; ++j) {
      const auto& lim = arm_.limits[static_cast<std::size_t>(j)];
      if (lim.continuous) continue;
      const double q = q_[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      const double hi_b = lim.pos_max - params_.limit_margin;
      const double lo_b = lim.pos_min + params_.limit_margin;
      if (q > hi_b - params_.limit_band) lin_.push_back(LinCon{0, i, j, 1.0, hi_b});
      if (q < lo_b + params_.limit_band) lin_.push_back(LinCon{0, i, j, -1.0, -lo_b});
    }
  }
  if (params_.acc_bounds) {
    for (int k = 1; k < params_.ch; ++k) {
      for (int j = 0; j < n_; ++j) {
        const double a = arm_.limits[static_cast<std::size_t>(j)].acc_max * params_.ts;
        const double du = guess[k * n_ + j] - guess[(k - 1) * n_ + j];
        if (du > 0.3 * a) lin_.push_back(LinCon{1, k, j, 1.0, a});
        if (du < -0.3 * a) lin_.push_back(LinCon{1, k, j, -1.0, a});
      }
    }
  }
}

}  // namespace sai::rt::nmpc
