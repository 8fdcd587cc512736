#include "rt/nmpc/horizon_problem.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "rt/nmpc/self_collision.hpp"
#include "rt/nmpc/shooting.hpp"
#include "shared/math/quaternion.hpp"

namespace sai::rt::nmpc {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

HorizonProblem::HorizonProblem(const robot::ArmModel& arm, const NmpcParams& params,
                               std::span<const CapsuleGeom> capsules,
                               const HorizonObstacles& obstacles, const ConstraintScreen& screen)
    : arm_(arm),
      params_(params),
      capsules_(capsules),
      obstacles_(obstacles),
      screen_(screen),
      n_(arm.chain.dof()),
      nu_(arm.chain.dof() * params.ch),
      pool_(params.threads) {
  const auto nu = static_cast<std::size_t>(nu_);
  lb_.assign(nu, 0.0);
  ub_.assign(nu, 0.0);
  guess_.assign(nu, 0.0);
  cache_u_.assign(nu, 0.0);
  cache_grad_.assign(nu, 0.0);
  acc_.assign(static_cast<std::size_t>(n_), 0.0);
  cons_tmp_.assign(static_cast<std::size_t>(screen.max_size()), 0.0);
  q_traj_.resize(static_cast<std::size_t>(params_.ph + 1));
  step_cost_.assign(static_cast<std::size_t>(params_.ph + 1), 0.0);
  step_grad_.assign(static_cast<std::size_t>((params_.ph + 1) * n_), 0.0);
  scratch_.resize(static_cast<std::size_t>(pool_.threads()));
  for (auto& s : scratch_) {
    s.j6.resize(6, n_);
    s.jq.resize(4, n_);
    s.j3.resize(3, n_);
  }
}

void HorizonProblem::reserve(int max_obstacles, std::size_t self_pairs) {
  const std::size_t max_groups =
      static_cast<std::size_t>(params_.ph) *
      (capsules_.size() * static_cast<std::size_t>(max_obstacles) + self_pairs);
  if (group_value_.size() < max_groups + 1) {
    group_value_.assign(max_groups + 1, 0.0);
    group_grad_.assign((max_groups + 1) * static_cast<std::size_t>(n_), 0.0);
  }
}

void HorizonProblem::set(const hal::JointArray& q0, const Eigen::Vector3d& p_goal,
                         const Eigen::Quaterniond& xi_goal, double th_eff) noexcept {
  q0_ = q0;
  p_goal_ = p_goal;
  xi_goal_ = xi_goal;
  pi_d_ = math::quaternion_error_matrix(xi_goal_);
  th_eff_ = th_eff;
  cache_valid_ = false;
}

void HorizonProblem::eval_body(void* ctx, int worker, int begin, int end) {
  static_cast<HorizonProblem*>(ctx)->eval_steps(worker, begin, end);
}

void HorizonProblem::eval_steps(int worker, int begin, int end) noexcept {
  auto& w = scratch_[static_cast<std::size_t>(worker)];
  const auto groups = screen_.groups();
  const auto pairs = screen_.pairs();
  Eigen::Vector3d pr = Eigen::Vector3d::Zero();
  Eigen::Vector3d po = Eigen::Vector3d::Zero();
  Eigen::Vector3d best_pr = Eigen::Vector3d::Zero();
  Eigen::Vector3d best_po = Eigen::Vector3d::Zero();
  for (int i = begin; i < end; ++i) {  // i = 0..ph
    const auto& q = q_traj_[static_cast<std::size_t>(i)];
    arm_.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(n_)), w.fk);
    // Pose cost of step i (P_f at ph) and its gradient w.r.t. q_i.
    const bool terminal = i == params_.ph;
    const double wp = terminal ? params_.pf_pos : params_.q_pos;
    const double wq = terminal ? params_.pf_quat : params_.q_quat;
    const Eigen::Vector3d ep = p_goal_ - w.fk.ee.translation();
    const Eigen::Quaterniond xi = math::quaternion_from_rotation(w.fk.ee.linear());
    const Eigen::Vector3d eq = pi_d_ * math::wxyz(xi);
    step_cost_[static_cast<std::size_t>(i)] = wp * ep.squaredNorm() + wq * eq.squaredNorm();
    double* gq = &step_grad_[static_cast<std::size_t>(i * n_)];
    if (i > 0) {
      arm_.chain.ee_jacobian(w.fk, w.j6);
      kinematics::Chain::quaternion_jacobian(xi, w.j6, w.jq);
      // d/dq [wp |ep|^2 + wq |Pi xi|^2] = -2 wp ep^T Jv + 2 wq eq^T Pi Jq
      const Eigen::Matrix<double, 1, 4> eqpi = (2.0 * wq) * (eq.transpose() * pi_d_);
      const Eigen::Matrix<double, 1, 3> epw = (-2.0 * wp) * ep.transpose();
      for (int j = 0; j < n_; ++j) {
        gq[j] = epw.dot(w.j6.block<3, 1>(0, j).transpose()) + eqpi.dot(w.jq.col(j).transpose());
      }
    } else {
      for (int j = 0; j < n_; ++j) gq[j] = 0.0;
    }
    if (i == 0) continue;
    // Collision groups of step i: max over the group's pairs of (threshold - sd) and its
    // gradient w.r.t. q_i (threshold TH_eff for obstacles, margin_m + inner_margin for self
    // pairs).
    const int gb = screen_.step_begin(i);
    const int ge = screen_.step_begin(i + 1);
    const int s = i * params_.check_substeps;
    for (int g = gb; g < ge; ++g) {
      const auto& grp = groups[static_cast<std::size_t>(g)];
      double best = kInf;  // min slack sd - threshold
      double best_sd = kInf;
      int best_p = grp.first;
      for (int p = grp.first; p < grp.first + grp.count; ++p) {
        const auto& pair = pairs[static_cast<std::size_t>(p)];
        const auto& c = capsules_[static_cast<std::size_t>(pair.capsule)];
        const double sd =
            pair.self()
                ? self_distance(w.fk, c, capsules_[static_cast<std::size_t>(pair.other())], pr, po)
                : signed_distance(c.shape.get(), capsule_pose(w.fk, c),
                                  obstacles_.geometry(pair.obstacle),
                                  obstacles_.pose(pair.obstacle, s), pr, po);
        const double slack = sd - screen_.threshold(pair, th_eff_);
        if (slack < best) {
          best = slack;
          best_sd = sd;
          best_p = p;
          best_pr = pr;
          best_po = po;
        }
      }
      group_value_[static_cast<std::size_t>(g)] = -best;
      const auto& bp = pairs[static_cast<std::size_t>(best_p)];
      const auto& c = capsules_[static_cast<std::size_t>(bp.capsule)];
      // eq. 4.60: d sd / dq = (p_r - p_o)^T / sd * J_p(p_r) (- J_p(p_o) of the other body for a
      // self pair)
      Eigen::Vector3d nrm;
      if (std::abs(best_sd) > 1e-9 && (best_pr - best_po).norm() > 1e-12) {
        nrm = (best_pr - best_po) / best_sd;
      } else {
        // Touching (witness points coincide): the direction between the centres.
        const Eigen::Vector3d cc = capsule_pose(w.fk, c).translation();
        const Eigen::Vector3d oc =
            bp.self() ? Eigen::Vector3d(
                            capsule_pose(w.fk, capsules_[static_cast<std::size_t>(bp.other())])
                                .translation())
                      : Eigen::Vector3d(obstacles_.pose(bp.obstacle, s) *
                                        obstacles_.geometry(bp.obstacle)->aabb_center);
        nrm = cc - oc;
        const double nn = nrm.norm();
        nrm = nn > 1e-12 ? Eigen::Vector3d(nrm / nn) : Eigen::Vector3d::UnitZ();
      }
      arm_.chain.position_jacobian(w.fk, c.link, best_pr, w.j3);
      double* gg = &group_grad_[static_cast<std::size_t>(g * n_)];
      for (int j = 0; j < n_; ++j) gg[j] = -nrm.dot(w.j3.col(j));
      if (bp.self()) {
        const int link_b = capsules_[static_cast<std::size_t>(bp.other())].link;
        arm_.chain.position_jacobian(w.fk, link_b, best_po, w.j3);
        for (int j = 0; j < n_; ++j) gg[j] += nrm.dot(w.j3.col(j));
      }
    }
  }
}

void HorizonProblem::evaluate(const double* u) noexcept {
  if (cache_valid_ &&
      std::memcmp(u, cache_u_.data(), sizeof(double) * static_cast<std::size_t>(nu_)) == 0) {
    return;
  }
  std::memcpy(cache_u_.data(), u, sizeof(double) * static_cast<std::size_t>(nu_));
  const double ts = params_.ts;
  const int ch = params_.ch;
  const int ph = params_.ph;
  shooting_rollout(q0_, u, n_, ph, ch, ts, q_traj_);
  pool_.run(ph + 1, &HorizonProblem::eval_body, this);
  double f = 0.0;
  for (int i = 0; i <= ph; ++i) f += step_cost_[static_cast<std::size_t>(i)];
  if (q_ref_ != nullptr && q_ref_weight_ > 0.0) {
    for (int i = 1; i <= ph; ++i) {
      for (int j = 0; j < n_; ++j) {
        const double e = q_traj_[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] -
                         (*q_ref_)[static_cast<std::size_t>(j)];
        f += q_ref_weight_ * e * e;
        step_grad_[static_cast<std::size_t>(i * n_ + j)] += 2.0 * q_ref_weight_ * e;
      }
    }
  }
  // Gradient: suffix sums over steps (S_U^T structure of eq. 4.48).
  std::fill(cache_grad_.begin(), cache_grad_.end(), 0.0);
  double* acc = acc_.data();  // running suffix sum
  for (int j = 0; j < n_; ++j) acc[j] = 0.0;
  // Last input: sum_{i >= ch} (i - ch + 1) g_i.
  for (int i = ch; i <= ph; ++i) {
    for (int j = 0; j < n_; ++j) {
      cache_grad_[static_cast<std::size_t>((ch - 1) * n_ + j)] +=
          ts * (i - ch + 1) * step_grad_[static_cast<std::size_t>(i * n_ + j)];
    }
  }
  // Other inputs k: sum_{i > k} g_i.
  for (int i = ph; i >= 1; --i) {
    for (int j = 0; j < n_; ++j) acc[j] += step_grad_[static_cast<std::size_t>(i * n_ + j)];
    const int k = i - 1;
    if (k < ch - 1) {
      for (int j = 0; j < n_; ++j) cache_grad_[static_cast<std::size_t>(k * n_ + j)] += ts * acc[j];
    }
  }
  // U^T R_bar U, R_bar = diag(R, .., R, N R) with N = ph - ch + 1 (the held input).
  const double nweight = static_cast<double>(ph - ch + 1);
  for (int k = 0; k < ch; ++k) {
    const double rk = params_.r * (k == ch - 1 ? nweight : 1.0);
    for (int j = 0; j < n_; ++j) {
      const double uk = u[k * n_ + j];
      f += rk * uk * uk;
      cache_grad_[static_cast<std::size_t>(k * n_ + j)] += 2.0 * rk * uk;
    }
  }
  cache_cost_ = f;
  cache_valid_ = true;
}

double HorizonProblem::cost(const double* u, double* grad) noexcept {
  evaluate(u);
  if (grad != nullptr) std::copy(cache_grad_.begin(), cache_grad_.end(), grad);
  return cache_cost_;
}

void HorizonProblem::constraints(const double* u, double* g, double* grad) noexcept {
  evaluate(u);
  const auto groups = screen_.groups();
  const auto lin = screen_.linear();
  const int ng = static_cast<int>(groups.size());
  const int m = screen_.size();
  const double ts = params_.ts;
  const auto row_len = static_cast<std::size_t>(nu_);
  if (grad != nullptr) std::fill(grad, grad + static_cast<std::size_t>(m) * row_len, 0.0);
  for (int c = 0; c < ng; ++c) {
    g[c] = group_value_[static_cast<std::size_t>(c)];
    if (grad == nullptr) continue;
    const int i = groups[static_cast<std::size_t>(c)].step;
    const double* gq = &group_grad_[static_cast<std::size_t>(c * n_)];
    double* row = grad + static_cast<std::size_t>(c) * row_len;
    for (int k = 0; k < params_.ch; ++k) {
      const double cf = ts * shooting_coef(i, k, params_.ch);
      if (cf == 0.0) continue;
      for (int j = 0; j < n_; ++j) row[k * n_ + j] = cf * gq[j];
    }
  }
  for (int c = 0; c < static_cast<int>(lin.size()); ++c) {
    const auto& l = lin[static_cast<std::size_t>(c)];
    const int r = ng + c;
    double* row = grad != nullptr ? grad + static_cast<std::size_t>(r) * row_len : nullptr;
    if (l.kind == 0) {
      g[r] = l.sign * q_traj_[static_cast<std::size_t>(l.step)][static_cast<std::size_t>(l.joint)] -
             l.bound;
      if (row != nullptr) {
        for (int k = 0; k < params_.ch; ++k) {
          row[k * n_ + l.joint] = l.sign * ts * shooting_coef(l.step, k, params_.ch);
        }
      }
    } else {
      g[r] = l.sign * (u[l.step * n_ + l.joint] - u[(l.step - 1) * n_ + l.joint]) - l.bound;
      if (row != nullptr) {
        row[l.step * n_ + l.joint] = l.sign;
        row[(l.step - 1) * n_ + l.joint] = -l.sign;
      }
    }
  }
}

double HorizonProblem::max_violation(const double* u) noexcept {
  constraints(u, cons_tmp_.data(), nullptr);
  const int m = screen_.size();
  double mx = -kInf;
  for (int c = 0; c < m; ++c) mx = std::max(mx, cons_tmp_[static_cast<std::size_t>(c)]);
  return m == 0 ? -1.0 : mx;
}

}  // namespace sai::rt::nmpc
