#include "rt/nmpc/nmpc_planner.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <nlopt.h>

#include "shared/math/quaternion.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::rt::nmpc {

namespace {
constexpr int kMaxExtraObstacles = 16;
constexpr double kInf = std::numeric_limits<double>::infinity();

inline bool finite_span(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}
}  // namespace

const char* to_string(FailureReason r) {
  switch (r) {
    case FailureReason::kNone: return "none";
    case FailureReason::kBadInput: return "bad-input";
    case FailureReason::kGoalInCollision: return "goal-in-collision";
    case FailureReason::kInfeasible: return "infeasible";
    case FailureReason::kCheckFailed: return "check-failed";
    case FailureReason::kUnknownObstacle: return "unknown-obstacle";
  }
  return "unknown";
}

Result<NmpcParams> NmpcPlanner::params_for(const robot::RobotModel& robot,
                                           const std::filesystem::path* scene) {
  NmpcParams p;
  if (!robot.source.empty() && std::filesystem::exists(robot.source)) {
    auto r = load_nmpc_params(robot.source);
    if (!r) return std::unexpected(r.error());
    p = *r;
  }
  if (scene != nullptr) {
    auto root = config::Node::load_file(*scene);
    if (!root) return std::unexpected(root.error());
    if (root->has("nmpc")) {
      auto sec = root->child("nmpc");
      if (!sec) return std::unexpected(sec.error());
      auto r = parse_nmpc_params(*sec, p);
      if (!r) return std::unexpected(r.error());
      p = *r;
    }
  }
  auto v = validate(p, robot.source.string());
  if (!v) return std::unexpected(v.error());
  return p;
}

Result<std::unique_ptr<NmpcPlanner>> NmpcPlanner::create(const robot::RobotModel& robot, int arm,
                                                         const std::filesystem::path* scene) {
  if (arm < 0 || arm >= static_cast<int>(robot.arms.size())) {
    return make_error(ErrorCode::kInvalidArgument,
                      robot.source.string() + ": arm index " + std::to_string(arm) +
                          " out of range (the model has " + std::to_string(robot.arms.size()) +
                          " arms)");
  }
  if (robot.arms[static_cast<std::size_t>(arm)].capsules.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      robot.source.string() + ": arms[" + std::to_string(arm) +
                          "].capsules: NMPC-MP needs collision capsules (add them, docs/robots.md)");
  }
  auto p = params_for(robot, scene);
  if (!p) return std::unexpected(p.error());
  return std::make_unique<NmpcPlanner>(robot, arm, *p);
}

NmpcPlanner::NmpcPlanner(const robot::RobotModel& robot, int arm, NmpcParams params)
    : robot_(robot),
      arm_(robot.arms[static_cast<std::size_t>(arm)]),
      params_(params),
      n_(arm_.chain.dof()),
      nu_(arm_.chain.dof() * params.ch),
      samples_(params.ph * params.check_substeps + 1),
      pool_(params.threads) {
  capsules_ = make_capsules(arm_);
  shape_slots_.resize(kMaxObstacles);
  for (const auto& b : robot.static_boxes) {
    boxes_.push_back(std::make_shared<fcl::Boxd>(b.size.x(), b.size.y(), b.size.z()));
    boxes_.back()->computeLocalAABB();
  }
  extras_.reserve(kMaxExtraObstacles);
  const int max_obs = kMaxObstacles + static_cast<int>(boxes_.size()) + kMaxExtraObstacles + 16;
  obstacles_.resize(static_cast<std::size_t>(max_obs));
  poses_.resize(static_cast<std::size_t>(max_obs * samples_));
  const int k = static_cast<int>(capsules_.size());
  const std::size_t max_pairs = static_cast<std::size_t>(params_.ph * k * max_obs);
  pairs_.reserve(max_pairs);
  groups_.reserve(max_pairs);
  step_group_begin_.resize(static_cast<std::size_t>(params_.ph + 2));
  const std::size_t max_lin = static_cast<std::size_t>(2 * n_ * (params_.ph + params_.ch));
  lin_.reserve(max_lin);
  const std::size_t max_m = static_cast<std::size_t>(params_.max_constraints) + max_lin;
  tol_.assign(max_m, 0.0);
  cons_tmp_.assign(max_m, 0.0);
  lb_.assign(static_cast<std::size_t>(nu_), 0.0);
  ub_.assign(static_cast<std::size_t>(nu_), 0.0);
  guess_.assign(static_cast<std::size_t>(nu_), 0.0);
  cache_u_.assign(static_cast<std::size_t>(nu_), 0.0);
  cache_grad_.assign(static_cast<std::size_t>(nu_), 0.0);
  x_.assign(static_cast<std::size_t>(nu_), 0.0);
  best_x_.assign(static_cast<std::size_t>(nu_), 0.0);
  prev_u_.assign(static_cast<std::size_t>(nu_), 0.0);
  tmp_.assign(static_cast<std::size_t>(nu_), 0.0);
  rejected_.assign(static_cast<std::size_t>(nu_), 0.0);
  q_traj_.resize(static_cast<std::size_t>(params_.ph + 1));
  step_cost_.assign(static_cast<std::size_t>(params_.ph + 1), 0.0);
  step_grad_.assign(static_cast<std::size_t>((params_.ph + 1) * n_), 0.0);
  group_value_.assign(max_pairs + 1, 0.0);
  group_grad_.assign((max_pairs + 1) * static_cast<std::size_t>(n_), 0.0);
  check_q_.resize(static_cast<std::size_t>(samples_));
  extra_q_.resize(static_cast<std::size_t>(params_.ph + 1));
  extra_fk_.resize(static_cast<std::size_t>(params_.ph + 1));
  check_min_.assign(static_cast<std::size_t>(samples_), 0.0);
  scratch_.resize(static_cast<std::size_t>(pool_.threads()));
  for (auto& s : scratch_) {
    s.j6.resize(6, n_);
    s.jq.resize(4, n_);
    s.j3.resize(3, n_);
  }
  // Diagonal preconditioning of SLSQP (its BFGS matrix starts at the identity in every solve):
  // y_k = d_k u_k with d_k^2 ~ the cost Hessian's diagonal for input k: 2 R_bar_k plus the pose
  // terms through S_U (eq. 4.48) with a nominal |J|^2 of 0.1 m^2 (position) / 0.25 (quaternion).
  scale_.assign(static_cast<std::size_t>(nu_), 1.0);
  unscaled_.assign(static_cast<std::size_t>(nu_), 0.0);
  slb_.assign(static_cast<std::size_t>(nu_), 0.0);
  sub_.assign(static_cast<std::size_t>(nu_), 0.0);
  for (int k = 0; k < params_.ch; ++k) {
    const double nweight = static_cast<double>(params_.ph - params_.ch + 1);
    double h = 2.0 * params_.r * (k == params_.ch - 1 ? nweight : 1.0);
    for (int i = 1; i <= params_.ph; ++i) {
      const double c = params_.ts * coef(i, k);
      const bool term = i == params_.ph;
      h += 2.0 * c * c * (0.1 * (term ? params_.pf_pos : params_.q_pos) +
                          0.25 * (term ? params_.pf_quat : params_.q_quat));
    }
    const double d = std::sqrt(std::max(h, 1e-6));
    for (int j = 0; j < n_; ++j) scale_[static_cast<std::size_t>(k * n_ + j)] = d;
  }
  opt_ = nlopt_create(NLOPT_LD_SLSQP, static_cast<unsigned>(nu_));
  restore_opt_ = nlopt_create(NLOPT_LD_SLSQP, static_cast<unsigned>(nu_));
}

NmpcPlanner::~NmpcPlanner() {
  if (opt_ != nullptr) nlopt_destroy(opt_);
  if (restore_opt_ != nullptr) nlopt_destroy(restore_opt_);
}

void NmpcPlanner::add_static_geometry(const StaticGeometry& g) {
  if (static_cast<int>(extras_.size()) < kMaxExtraObstacles) extras_.push_back(g);
}

void NmpcPlanner::connect_peer(NmpcPlanner& peer) {
  peer_arm_ = &peer.arm_;
  peer_capsules_ = make_capsules(peer.arm_);
  peer_prediction_ = &peer.prediction_;
  const std::size_t max_obs =
      kMaxObstacles + boxes_.size() + kMaxExtraObstacles + peer_capsules_.size();
  if (obstacles_.size() < max_obs) {
    obstacles_.resize(max_obs);
    poses_.resize(max_obs * static_cast<std::size_t>(samples_));
    const std::size_t max_pairs = static_cast<std::size_t>(params_.ph) * capsules_.size() * max_obs;
    pairs_.reserve(max_pairs);
    groups_.reserve(max_pairs);
    group_value_.assign(max_pairs + 1, 0.0);
    group_grad_.assign((max_pairs + 1) * static_cast<std::size_t>(n_), 0.0);
  }
}

double NmpcPlanner::coef(int i, int k) const noexcept {
  const int ch = params_.ch;
  double c = (k < std::min(i, ch)) ? 1.0 : 0.0;
  if (k == ch - 1 && i > ch) c += static_cast<double>(i - ch);
  return c;
}

void NmpcPlanner::rollout(const double* u, std::vector<hal::JointArray>& q) const noexcept {
  q[0] = q0_;
  const double ts = params_.ts;
  for (int i = 1; i <= params_.ph; ++i) {
    const int k = std::min(i - 1, params_.ch - 1);
    for (int j = 0; j < n_; ++j) {
      q[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] =
          q[static_cast<std::size_t>(i - 1)][static_cast<std::size_t>(j)] +
          ts * u[k * n_ + j];
    }
  }
}

void NmpcPlanner::build_obstacles(const ObstacleSet& obstacles, std::int64_t now_ns) noexcept {
  num_obstacles_ = 0;
  const double dt_sample = params_.ts / params_.check_substeps;
  const double age = obstacles.stamp_ns != 0 ? 1e-9 * static_cast<double>(now_ns - obstacles.stamp_ns)
                                             : 0.0;
  auto add = [&](const fcl::CollisionGeometryd* g, bool is_static) -> Eigen::Isometry3d* {
    auto& o = obstacles_[static_cast<std::size_t>(num_obstacles_)];
    o.geom = g;
    o.is_static = is_static;
    return &poses_[static_cast<std::size_t>(num_obstacles_++ * samples_)];
  };
  const int count = std::clamp(obstacles.count, 0, kMaxObstacles);
  for (int l = 0; l < count; ++l) {
    const auto& o = obstacles.items[static_cast<std::size_t>(l)];
    const auto* g = shape_slots_[static_cast<std::size_t>(l)].set(o);
    if (g == nullptr) continue;
    const bool moving = o.velocity[0] != 0.0 || o.velocity[1] != 0.0 || o.velocity[2] != 0.0;
    Eigen::Isometry3d* p = add(g, !moving);
    for (int s = 0; s < samples_; ++s) p[s] = obstacle_pose(o, age + s * dt_sample);
  }
  for (std::size_t b = 0; b < boxes_.size(); ++b) {
    Eigen::Isometry3d* p = add(boxes_[b].get(), true);
    for (int s = 0; s < samples_; ++s) p[s] = robot_.static_boxes[b].pose;
  }
  for (const auto& e : extras_) {
    Eigen::Isometry3d* p = add(e.geometry.get(), true);
    for (int s = 0; s < samples_; ++s) p[s] = e.pose;
  }
  if (peer_prediction_ != nullptr) {
    if (peer_prediction_->update()) {
      peer_pred_ = peer_prediction_->read();
      have_peer_pred_ = true;
    }
    if (have_peer_pred_) {
      const int first = num_obstacles_;
      for (const auto& c : peer_capsules_) add(c.shape.get(), false);
      const int pdof = peer_arm_->chain.dof();
      hal::JointArray q{};
      for (int s = 0; s < samples_; ++s) {
        const double t = 1e-9 * static_cast<double>(now_ns - peer_pred_.stamp_ns) + s * dt_sample;
        double x = peer_pred_.dt > 0 ? t / peer_pred_.dt : 0.0;
        x = std::clamp(x, 0.0, static_cast<double>(peer_pred_.steps));
        const int k0 = std::min(static_cast<int>(x), std::max(peer_pred_.steps - 1, 0));
        const int k1 = std::min(k0 + 1, peer_pred_.steps);
        const double f = std::clamp(x - k0, 0.0, 1.0);
        for (int j = 0; j < pdof; ++j) {
          const auto uj = static_cast<std::size_t>(j);
          q[uj] = (1 - f) * peer_pred_.q[static_cast<std::size_t>(k0)][uj] +
                  f * peer_pred_.q[static_cast<std::size_t>(k1)][uj];
        }
        peer_arm_->chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(pdof)),
                                 peer_fk_);
        for (std::size_t c = 0; c < peer_capsules_.size(); ++c) {
          poses_[static_cast<std::size_t>((first + static_cast<int>(c)) * samples_ + s)] =
              capsule_pose(peer_fk_, peer_capsules_[c]);
        }
      }
    }
  }
}

double NmpcPlanner::pair_distance(WorkerScratch& w, int capsule, int obstacle, int sample,
                                  Eigen::Vector3d& pr, Eigen::Vector3d& po) noexcept {
  const auto& c = capsules_[static_cast<std::size_t>(capsule)];
  const auto& o = obstacles_[static_cast<std::size_t>(obstacle)];
  const Eigen::Isometry3d tc = capsule_pose(w.fk, c);
  const Eigen::Isometry3d& to = poses_[static_cast<std::size_t>(obstacle * samples_ + sample)];
  return signed_distance(c.shape.get(), tc, o.geom, to, pr, po);
}

namespace {
// Lower bound on the distance between two geometries from their bounding spheres.
double sphere_bound(const fcl::CollisionGeometryd* a, const Eigen::Isometry3d& ta,
                    const fcl::CollisionGeometryd* b, const Eigen::Isometry3d& tb) {
  const Eigen::Vector3d ca = ta * a->aabb_center;
  const Eigen::Vector3d cb = tb * b->aabb_center;
  return (ca - cb).norm() - a->aabb_radius - b->aabb_radius;
}
}  // namespace

void NmpcPlanner::screen(const double* extra) noexcept {
  // Distances of every pair on the guess trajectory (and on `extra`, a rejected solution);
  // keep those below TH_eff + margin.
  if (extra != nullptr) {
    rollout(extra, q_traj_);
    extra_q_ = q_traj_;
  }
  rollout(guess_.data(), q_traj_);
  pairs_.clear();
  groups_.clear();
  auto& w = scratch_[0];
  const double keep = th_eff_ + params_.screen_margin;
  const int nk = static_cast<int>(capsules_.size());
  Eigen::Vector3d pr = Eigen::Vector3d::Zero();
  Eigen::Vector3d po = Eigen::Vector3d::Zero();
  // First pass: candidate groups with their min sd (group_value_ used as scratch for sd).
  for (int i = 1; i <= params_.ph; ++i) {
    const auto& q = q_traj_[static_cast<std::size_t>(i)];
    arm_.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(n_)), w.fk);
    if (extra != nullptr) {
      const auto& qe = extra_q_[static_cast<std::size_t>(i)];
      arm_.chain.forward(std::span<const double>(qe.data(), static_cast<std::size_t>(n_)),
                         extra_fk_[static_cast<std::size_t>(i)]);
    }
    const int s = i * params_.check_substeps;
    for (int k = 0; k < nk; ++k) {
      const auto& c = capsules_[static_cast<std::size_t>(k)];
      const Eigen::Isometry3d tc = capsule_pose(w.fk, c);
      for (int l = 0; l < num_obstacles_; ++l) {
        const auto& o = obstacles_[static_cast<std::size_t>(l)];
        const auto& to = poses_[static_cast<std::size_t>(l * samples_ + s)];
        double sd = sphere_bound(c.shape.get(), tc, o.geom, to) > keep
                        ? kInf
                        : signed_distance(c.shape.get(), tc, o.geom, to, pr, po);
        if (extra != nullptr && sd > keep) {
          const Eigen::Isometry3d te = capsule_pose(extra_fk_[static_cast<std::size_t>(i)], c);
          if (sphere_bound(c.shape.get(), te, o.geom, to) <= keep) {
            sd = std::min(sd, signed_distance(c.shape.get(), te, o.geom, to, pr, po));
          }
        }
        if (sd > keep) continue;
        const bool new_group =
            groups_.empty() || groups_.back().step != i ||
            params_.aggregation == Aggregation::kPair ||
            (params_.aggregation == Aggregation::kCapsule &&
             pairs_.back().capsule != k);
        if (new_group) {
          groups_.push_back(Group{i, static_cast<int>(pairs_.size()), 0});
          group_value_[groups_.size() - 1] = sd;
        } else {
          group_value_[groups_.size() - 1] = std::min(group_value_[groups_.size() - 1], sd);
        }
        pairs_.push_back(Pair{k, l});
        ++groups_.back().count;
      }
    }
  }
  // Too many groups: keep the max_constraints closest ones (in step order).
  const int ng = static_cast<int>(groups_.size());
  if (ng > params_.max_constraints) {
    // Threshold = the max_constraints-th smallest sd (selection on a copy in cons_tmp_ is
    // bounded by its size; fall back to a cut by a running threshold otherwise).
    double lo = -1e9;
    double hi = keep;
    for (int it = 0; it < 40; ++it) {  // bisection on the sd threshold: no allocation
      const double mid = 0.5 * (lo + hi);
      int cnt = 0;
      for (int g = 0; g < ng; ++g) cnt += group_value_[static_cast<std::size_t>(g)] <= mid ? 1 : 0;
      if (cnt > params_.max_constraints) hi = mid; else lo = mid;
    }
    int out = 0;
    for (int g = 0; g < ng; ++g) {
      if (group_value_[static_cast<std::size_t>(g)] <= lo && out < params_.max_constraints) {
        groups_[static_cast<std::size_t>(out++)] = groups_[static_cast<std::size_t>(g)];
      }
    }
    groups_.resize(static_cast<std::size_t>(out));
  }
  // Step index ranges.
  std::size_t g = 0;
  for (int i = 0; i <= params_.ph + 1; ++i) {
    while (g < groups_.size() && groups_[g].step < i) ++g;
    step_group_begin_[static_cast<std::size_t>(i)] = static_cast<int>(g);
  }
  // Linear constraints.
  lin_.clear();
  for (int i = 1; i <= params_.ph; ++i) {
    for (int j = 0; j < n_; ++j) {
      const auto& lim = arm_.limits[static_cast<std::size_t>(j)];
      if (lim.continuous) continue;
      const double q = q_traj_[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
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
        const double du = guess_[static_cast<std::size_t>(k * n_ + j)] -
                          guess_[static_cast<std::size_t>((k - 1) * n_ + j)];
        if (du > 0.3 * a) lin_.push_back(LinCon{1, k, j, 1.0, a});
        if (du < -0.3 * a) lin_.push_back(LinCon{1, k, j, -1.0, a});
      }
    }
  }
  m_ = static_cast<int>(groups_.size() + lin_.size());
  stats_.collision_constraints = static_cast<int>(groups_.size());
  stats_.constraints = m_;
  cache_valid_ = false;
}

void NmpcPlanner::prepare(std::span<const double> q0, std::span<const double> v0,
                          const GoalPose& goal, const ObstacleSet& obstacles, std::int64_t now_ns,
                          std::span<const double> guess) noexcept {
  q0_.fill(0.0);
  v0_.fill(0.0);
  for (int j = 0; j < n_ && j < static_cast<int>(q0.size()); ++j) q0_[static_cast<std::size_t>(j)] = q0[static_cast<std::size_t>(j)];
  for (int j = 0; j < n_ && j < static_cast<int>(v0.size()); ++j) v0_[static_cast<std::size_t>(j)] = v0[static_cast<std::size_t>(j)];
  p_goal_ = Eigen::Vector3d(goal.position[0], goal.position[1], goal.position[2]);
  xi_goal_ = Eigen::Quaterniond(goal.orientation[0], goal.orientation[1], goal.orientation[2],
                                goal.orientation[3]);
  if (xi_goal_.norm() < 1e-9) xi_goal_ = Eigen::Quaterniond::Identity();
  xi_goal_.normalize();
  pi_d_ = math::quaternion_error_matrix(xi_goal_);
  th_eff_ = params_.th + params_.inner_margin;
  build_obstacles(obstacles, now_ns);

  // Goal inside (within TH of) a static obstacle: unsolvable.
  goal_in_collision_ = false;
  {
    static thread_local fcl::Sphered probe(1e-3);
    probe.computeLocalAABB();
    Eigen::Isometry3d tp = Eigen::Isometry3d::Identity();
    tp.translation() = p_goal_;
    Eigen::Vector3d a;
    Eigen::Vector3d b;
    for (int l = 0; l < num_obstacles_; ++l) {
      const auto& o = obstacles_[static_cast<std::size_t>(l)];
      if (!o.is_static) continue;
      const auto& to = poses_[static_cast<std::size_t>(l * samples_)];
      if (sphere_bound(&probe, tp, o.geom, to) > params_.th) continue;
      if (signed_distance(&probe, tp, o.geom, to, a, b) < params_.th) goal_in_collision_ = true;
    }
  }

  // Bounds (velocity; u_0 also within acc_max * ts of the commanded velocity).
  for (int k = 0; k < params_.ch; ++k) {
    for (int j = 0; j < n_; ++j) {
      const auto& lim = arm_.limits[static_cast<std::size_t>(j)];
      const double v = lim.vel_max * params_.vel_scale;
      double lo = -v;
      double hi = v;
      if (k == 0 && params_.acc_bounds) {
        const double a = lim.acc_max * params_.ts;
        const double vc = std::clamp(v0_[static_cast<std::size_t>(j)], -v, v);
        lo = std::max(lo, vc - a);
        hi = std::min(hi, vc + a);
      }
      lb_[static_cast<std::size_t>(k * n_ + j)] = lo;
      ub_[static_cast<std::size_t>(k * n_ + j)] = hi;
    }
  }
  // Initial guess.
  stats_.warm = false;
  if (!guess.empty() && static_cast<int>(guess.size()) >= nu_) {
    std::copy_n(guess.begin(), nu_, guess_.begin());
  } else if (params_.warm_start && have_prev_) {
    const double shift = std::max(0.0, 1e-9 * static_cast<double>(now_ns - prev_stamp_ns_) / params_.ts);
    for (int k = 0; k < params_.ch; ++k) {
      const double x = k + shift;
      const int k0 = std::min(static_cast<int>(x), params_.ch - 1);
      const int k1 = std::min(k0 + 1, params_.ch - 1);
      const double f = std::clamp(x - static_cast<int>(x), 0.0, 1.0);
      for (int j = 0; j < n_; ++j) {
        guess_[static_cast<std::size_t>(k * n_ + j)] =
            (1 - f) * prev_u_[static_cast<std::size_t>(k0 * n_ + j)] +
            f * prev_u_[static_cast<std::size_t>(k1 * n_ + j)];
      }
    }
    stats_.warm = true;
  } else {
    std::fill(guess_.begin(), guess_.end(), 0.0);
  }
  for (int i = 0; i < nu_; ++i) {
    auto ui = static_cast<std::size_t>(i);
    guess_[ui] = std::clamp(std::isfinite(guess_[ui]) ? guess_[ui] : 0.0, lb_[ui], ub_[ui]);
  }
  screen();
}

void NmpcPlanner::eval_body(void* ctx, int worker, int begin, int end) {
  static_cast<NmpcPlanner*>(ctx)->eval_steps(worker, begin, end);
}

void NmpcPlanner::eval_steps(int worker, int begin, int end) noexcept {
  auto& w = scratch_[static_cast<std::size_t>(worker)];
  Eigen::Vector3d pr = Eigen::Vector3d::Zero();
  Eigen::Vector3d po = Eigen::Vector3d::Zero();
  Eigen::Vector3d best_pr = Eigen::Vector3d::Zero();
  Eigen::Vector3d best_po = Eigen::Vector3d::Zero();
  for (int i = begin; i < end; ++i) {  // i = 0..ph
    const auto& q = q_traj_[static_cast<std::size_t>(i)];
    arm_.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(n_)), w.fk);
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
        gq[j] = epw.dot(w.j6.block<3, 1>(0, j).transpose()) +
                eqpi.dot(w.jq.col(j).transpose());
      }
    } else {
      for (int j = 0; j < n_; ++j) gq[j] = 0.0;
    }
    if (!eval_constraints_ || i == 0) continue;
    const int gb = step_group_begin_[static_cast<std::size_t>(i)];
    const int ge = step_group_begin_[static_cast<std::size_t>(i + 1)];
    const int s = i * params_.check_substeps;
    for (int g = gb; g < ge; ++g) {
      const auto& grp = groups_[static_cast<std::size_t>(g)];
      double best = kInf;
      int best_k = 0;
      int best_l = 0;
      for (int p = grp.first; p < grp.first + grp.count; ++p) {
        const auto& pair = pairs_[static_cast<std::size_t>(p)];
        const double sd = pair_distance(w, pair.capsule, pair.obstacle, s, pr, po);
        if (sd < best) {
          best = sd;
          best_k = pair.capsule;
          best_l = pair.obstacle;
          best_pr = pr;
          best_po = po;
        }
      }
      group_value_[static_cast<std::size_t>(g)] = th_eff_ - best;
      // eq. 4.60: d sd / dq = (p_r - p_o)^T / sd * J_p(p_r)
      Eigen::Vector3d nrm;
      if (std::abs(best) > 1e-9 && (best_pr - best_po).norm() > 1e-12) {
        nrm = (best_pr - best_po) / best;
      } else {
        const auto& c = capsules_[static_cast<std::size_t>(best_k)];
        const Eigen::Vector3d cc = capsule_pose(w.fk, c).translation();
        const Eigen::Vector3d oc = poses_[static_cast<std::size_t>(best_l * samples_ + s)] *
                                   obstacles_[static_cast<std::size_t>(best_l)].geom->aabb_center;
        nrm = cc - oc;
        const double nn = nrm.norm();
        nrm = nn > 1e-12 ? Eigen::Vector3d(nrm / nn) : Eigen::Vector3d::UnitZ();
      }
      const int link = capsules_[static_cast<std::size_t>(best_k)].link;
      arm_.chain.position_jacobian(w.fk, link, best_pr, w.j3);
      double* gg = &group_grad_[static_cast<std::size_t>(g * n_)];
      for (int j = 0; j < n_; ++j) gg[j] = -nrm.dot(w.j3.col(j));
    }
  }
}

void NmpcPlanner::evaluate(const double* u) noexcept {
  if (cache_valid_ && std::memcmp(u, cache_u_.data(), sizeof(double) * static_cast<std::size_t>(nu_)) == 0) {
    return;
  }
  std::memcpy(cache_u_.data(), u, sizeof(double) * static_cast<std::size_t>(nu_));
  rollout(u, q_traj_);
  pool_.run(params_.ph + 1, &NmpcPlanner::eval_body, this);
  const double ts = params_.ts;
  const int ch = params_.ch;
  const int ph = params_.ph;
  double f = 0.0;
  for (int i = 0; i <= ph; ++i) f += step_cost_[static_cast<std::size_t>(i)];
  // Gradient: suffix sums over steps (S_U^T structure of eq. 4.48).
  std::fill(cache_grad_.begin(), cache_grad_.end(), 0.0);
  double* acc = tmp_.data();  // running suffix sum, size >= n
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

double NmpcPlanner::cost(const double* u, double* grad) noexcept {
  evaluate(u);
  if (grad != nullptr) std::copy(cache_grad_.begin(), cache_grad_.end(), grad);
  return cache_cost_;
}

void NmpcPlanner::constraints(const double* u, double* g, double* grad) noexcept {
  evaluate(u);
  const int ng = static_cast<int>(groups_.size());
  const double ts = params_.ts;
  if (grad != nullptr) std::fill(grad, grad + static_cast<std::size_t>(m_) * static_cast<std::size_t>(nu_), 0.0);
  for (int c = 0; c < ng; ++c) {
    g[c] = group_value_[static_cast<std::size_t>(c)];
    if (grad == nullptr) continue;
    const int i = groups_[static_cast<std::size_t>(c)].step;
    const double* gq = &group_grad_[static_cast<std::size_t>(c * n_)];
    double* row = grad + static_cast<std::size_t>(c) * static_cast<std::size_t>(nu_);
    for (int k = 0; k < params_.ch; ++k) {
      const double cf = ts * coef(i, k);
      if (cf == 0.0) continue;
      for (int j = 0; j < n_; ++j) row[k * n_ + j] = cf * gq[j];
    }
  }
  for (int c = 0; c < static_cast<int>(lin_.size()); ++c) {
    const auto& l = lin_[static_cast<std::size_t>(c)];
    const int r = ng + c;
    double* row = grad != nullptr ? grad + static_cast<std::size_t>(r) * static_cast<std::size_t>(nu_) : nullptr;
    if (l.kind == 0) {
      g[r] = l.sign * q_traj_[static_cast<std::size_t>(l.step)][static_cast<std::size_t>(l.joint)] - l.bound;
      if (row != nullptr) {
        for (int k = 0; k < params_.ch; ++k) row[k * n_ + l.joint] = l.sign * ts * coef(l.step, k);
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

double NmpcPlanner::max_violation(const double* u) noexcept {
  constraints(u, cons_tmp_.data(), nullptr);
  double mx = -kInf;
  for (int c = 0; c < m_; ++c) mx = std::max(mx, cons_tmp_[static_cast<std::size_t>(c)]);
  return m_ == 0 ? -1.0 : mx;
}

void NmpcPlanner::unscale(const double* y) noexcept {
  for (int i = 0; i < nu_; ++i) {
    unscaled_[static_cast<std::size_t>(i)] = y[i] / scale_[static_cast<std::size_t>(i)];
  }
}

double NmpcPlanner::nlopt_cost(unsigned, const double* y, double* grad, void* data) {
  auto* self = static_cast<NmpcPlanner*>(data);
  ++self->evals_;
  if (self->deadline_ns_ != 0 && realtime::monotonic_ns() > self->deadline_ns_) {
    nlopt_force_stop(self->opt_);
  }
  self->unscale(y);
  const double* x = self->unscaled_.data();
  const double f = self->cost(x, grad);
  if (grad != nullptr) {
    for (int i = 0; i < self->nu_; ++i) grad[i] /= self->scale_[static_cast<std::size_t>(i)];
  }
  self->record_if_feasible(x, f);
  return f;
}

void NmpcPlanner::record_if_feasible(const double* x, double f) noexcept {
  // SLSQP approaches active constraints from either side: accept iterates within half the inner
  // margin (the independent check against TH decides in the end).
  if (max_violation(x) > 0.5 * params_.inner_margin) return;
  if (!have_best_ || f < best_cost_) {
    std::copy(x, x + nu_, best_x_.begin());
    best_cost_ = f;
    have_best_ = true;
  }
}

double NmpcPlanner::nlopt_zero(unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<NmpcPlanner*>(data);
  ++self->evals_;
  if (grad != nullptr) std::fill(grad, grad + n, 0.0);
  if (self->have_best_ ||
      (self->deadline_ns_ != 0 && realtime::monotonic_ns() > self->deadline_ns_)) {
    nlopt_force_stop(self->restore_opt_);
  }
  (void)x;
  return 0.0;
}

void NmpcPlanner::nlopt_cons(unsigned, double* result, unsigned, const double* y, double* grad,
                             void* data) {
  auto* self = static_cast<NmpcPlanner*>(data);
  self->unscale(y);
  const double* x = self->unscaled_.data();
  self->constraints(x, result, grad);
  if (grad != nullptr) {
    const int nu = self->nu_;
    for (int c = 0; c < self->m_; ++c) {
      double* row = grad + static_cast<std::size_t>(c) * static_cast<std::size_t>(nu);
      for (int i = 0; i < nu; ++i) row[i] /= self->scale_[static_cast<std::size_t>(i)];
    }
  }
  if (self->restoring_) self->record_if_feasible(x, 0.0);
}

int NmpcPlanner::run_nlopt(nlopt_opt_s* opt, bool restoration, double* x, int max_eval,
                           double budget_ms) noexcept {
  restoring_ = restoration;
  nlopt_remove_inequality_constraints(opt);
  if (m_ > 0) {
    nlopt_add_inequality_mconstraint(opt, static_cast<unsigned>(m_), &NmpcPlanner::nlopt_cons,
                                     this, tol_.data());
  }
  // SLSQP sees y = scale_ * u (scale_ > 0): bounds, start and result are mapped.
  for (int i = 0; i < nu_; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    slb_[ui] = lb_[ui] * scale_[ui];
    sub_[ui] = ub_[ui] * scale_[ui];
    x[i] *= scale_[ui];
  }
  nlopt_set_lower_bounds(opt, slb_.data());
  nlopt_set_upper_bounds(opt, sub_.data());
  nlopt_set_min_objective(opt, restoration ? &NmpcPlanner::nlopt_zero : &NmpcPlanner::nlopt_cost,
                          this);
  nlopt_set_maxeval(opt, std::max(1, max_eval));
  nlopt_set_maxtime(opt, budget_ms > 0 ? budget_ms * 1e-3 : 0.0);
  nlopt_set_ftol_rel(opt, restoration ? 0.0 : params_.ftol_rel);
  nlopt_set_xtol_rel(opt, restoration ? 0.0 : 1e-8);
  double f = 0.0;
  const nlopt_result r = nlopt_optimize(opt, x, &f);
  for (int i = 0; i < nu_; ++i) x[i] /= scale_[static_cast<std::size_t>(i)];
  restoring_ = false;
  return static_cast<int>(r);
}

bool NmpcPlanner::restore() noexcept {
  std::copy(guess_.begin(), guess_.end(), x_.begin());
  have_best_ = false;
  best_cost_ = kInf;
  evals_ = 0;
  if (m_ == 0) return true;
  run_nlopt(restore_opt_, true, x_.data(), params_.restore_iterations, 0.0);
  stats_.restore_evaluations = evals_;
  stats_.restored = true;
  if (!have_best_) return false;
  std::copy(best_x_.begin(), best_x_.end(), guess_.begin());
  return true;
}

bool NmpcPlanner::solve(double* u) noexcept {
  const std::int64_t t0 = realtime::monotonic_ns();
  deadline_ns_ = params_.time_budget_ms > 0
                     ? t0 + static_cast<std::int64_t>(params_.time_budget_ms * 1e6)
                     : 0;
  // A repeated solve in the same plan() step (after a re-screen) gets what is left of the step's
  // budget, so one step stays within time_budget_ms (plus the check).
  if (deadline_ns_ != 0 && step_deadline_ns_ != 0) deadline_ns_ = std::min(deadline_ns_, step_deadline_ns_);
  stats_.restored = false;
  stats_.restore_evaluations = 0;
  stats_.evaluations = 0;
  const double viol = max_violation(guess_.data());
  stats_.guess_feasible = viol <= 0.5 * params_.inner_margin;
  if (!stats_.guess_feasible && params_.restoration) restore();
  // Main solve from the (restored) guess; the best feasible iterate wins.
  std::copy(guess_.begin(), guess_.end(), x_.begin());
  have_best_ = false;
  best_cost_ = kInf;
  if (max_violation(guess_.data()) <= 0.5 * params_.inner_margin) {
    std::copy(guess_.begin(), guess_.end(), best_x_.begin());
    best_cost_ = cost(guess_.data(), nullptr);
    have_best_ = true;
  }
  evals_ = 0;
  double budget = 0.0;
  if (deadline_ns_ != 0) {
    budget = 1e-6 * static_cast<double>(deadline_ns_ - realtime::monotonic_ns());
    if (budget <= 0.05) budget = 0.05;
  }
  stats_.nlopt_result = run_nlopt(opt_, false, x_.data(), params_.max_iterations, budget);
  stats_.evaluations = evals_;
  deadline_ns_ = 0;
  stats_.solve_ms = 1e-6 * static_cast<double>(realtime::monotonic_ns() - t0);
  if (!have_best_) return false;
  std::copy(best_x_.begin(), best_x_.end(), u);
  stats_.cost = best_cost_;
  return true;
}

bool NmpcPlanner::check(const double* u, double& min_sd) noexcept {
  min_sd = kInf;
  if (!finite_span(u, nu_)) return false;
  const int sub = params_.check_substeps;
  const double dts = params_.ts / sub;
  check_q_[0] = q0_;
  for (int s = 1; s < samples_; ++s) {
    const int k = std::min((s - 1) / sub, params_.ch - 1);
    for (int j = 0; j < n_; ++j) {
      check_q_[static_cast<std::size_t>(s)][static_cast<std::size_t>(j)] =
          check_q_[static_cast<std::size_t>(s - 1)][static_cast<std::size_t>(j)] + dts * u[k * n_ + j];
    }
  }
  auto& w = scratch_[0];
  Eigen::Vector3d pr = Eigen::Vector3d::Zero();
  Eigen::Vector3d po = Eigen::Vector3d::Zero();
  double sd0 = kInf;
  bool ok = true;
  for (int s = 0; s < samples_; ++s) {
    const auto& q = check_q_[static_cast<std::size_t>(s)];
    if (s > 0) {
      for (int j = 0; j < n_; ++j) {
        const auto& lim = arm_.limits[static_cast<std::size_t>(j)];
        const double qj = q[static_cast<std::size_t>(j)];
        if (!std::isfinite(qj)) return false;
        if (!lim.continuous && (qj > lim.pos_max - 0.5 * params_.limit_margin ||
                                qj < lim.pos_min + 0.5 * params_.limit_margin)) {
          // Allowed only if not moving further out than the start.
          const double q0j = q0_[static_cast<std::size_t>(j)];
          if ((qj > lim.pos_max - 0.5 * params_.limit_margin && qj > q0j + 1e-9) ||
              (qj < lim.pos_min + 0.5 * params_.limit_margin && qj < q0j - 1e-9)) {
            ok = false;
          }
        }
      }
    }
    arm_.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(n_)), w.fk);
    double smin = kInf;
    for (const auto& c : capsules_) {
      const Eigen::Isometry3d tc = capsule_pose(w.fk, c);
      for (int l = 0; l < num_obstacles_; ++l) {
        const auto& o = obstacles_[static_cast<std::size_t>(l)];
        const auto& to = poses_[static_cast<std::size_t>(l * samples_ + s)];
        const double bound = sphere_bound(c.shape.get(), tc, o.geom, to);
        if (bound > params_.th + 0.05) {
          smin = std::min(smin, bound);
          continue;
        }
        smin = std::min(smin, signed_distance(c.shape.get(), tc, o.geom, to, pr, po));
      }
    }
    check_min_[static_cast<std::size_t>(s)] = smin;
    if (s == 0) {
      sd0 = smin;
    } else {
      min_sd = std::min(min_sd, smin);
      if (smin < std::min(params_.th, sd0) - params_.check_tol) ok = false;
    }
  }
  return ok;
}

PlanStatus NmpcPlanner::plan(const PlannerInput& in, Plan& out) noexcept {
  stats_ = NmpcStepStats{};
  if (in.goal == nullptr) return PlanStatus::kNoGoal;
  if (in.state == nullptr || in.obstacles == nullptr) {
    stats_.failure = FailureReason::kBadInput;
    return PlanStatus::kFailed;
  }
  const auto& st = *in.state;
  const GoalPose& goal = *in.goal;
  if (!finite_span(st.position.data(), n_) || !finite_span(goal.position.data(), 3) ||
      !finite_span(goal.orientation.data(), 4)) {
    stats_.failure = FailureReason::kBadInput;
    return PlanStatus::kFailed;
  }
  // Unknown obstacle shapes fail closed: a plan that cannot be checked against an obstacle is
  // no plan (the servo holds once the last checked plan runs out).
  const int n_obstacles = std::clamp(in.obstacles->count, 0, kMaxObstacles);
  for (int l = 0; l < n_obstacles; ++l) {
    if (static_cast<int>(in.obstacles->items[static_cast<std::size_t>(l)].shape) >
        static_cast<int>(ObstacleShape::kCylinder)) {
      stats_.failure = FailureReason::kUnknownObstacle;
      return PlanStatus::kFailed;
    }
  }
  const std::span<const double> q0(st.position.data(), static_cast<std::size_t>(n_));
  const std::span<const double> v0(st.command.data(), static_cast<std::size_t>(n_));
  prepare(q0, v0, goal, *in.obstacles, in.now_ns);
  auto publish_still = [&] {
    if (have_prev_) return;
    auto& p = prediction_.write_buffer();
    p.steps = 0;
    p.dt = params_.ts;
    p.stamp_ns = in.now_ns;
    p.q[0] = q0_;
    prediction_.publish();
  };
  if (goal_in_collision_) {
    stats_.failure = FailureReason::kGoalInCollision;
    publish_still();
    return PlanStatus::kFailed;
  }
  step_deadline_ns_ = params_.time_budget_ms > 0
                          ? realtime::monotonic_ns() +
                                static_cast<std::int64_t>(params_.time_budget_ms * 1e6)
                          : 0;
  bool solved = solve(x_.data());
  double min_sd = 0.0;
  bool ok = solved && check(x_.data(), min_sd);
  if (!ok && solved) {
    // The solution ran into pairs the screen had left out: screen again on its trajectory too
    // and solve once more from the same guess.
    std::copy(x_.begin(), x_.end(), rejected_.begin());
    screen(rejected_.data());
    const int first_evals = stats_.evaluations;
    solved = solve(x_.data());
    stats_.evaluations += first_evals;
    stats_.rescreened = true;
    ok = solved && check(x_.data(), min_sd);
  }
  if (!ok && solved) {
    // Fallback: the (restored) initial guess, if it passes the check.
    std::copy(guess_.begin(), guess_.end(), x_.begin());
    ok = check(x_.data(), min_sd);
  }
  step_deadline_ns_ = 0;
  stats_.min_sd = min_sd;
  if (!ok) {
    stats_.failure = solved ? FailureReason::kCheckFailed : FailureReason::kInfeasible;
    publish_still();
    return PlanStatus::kFailed;
  }
  // Reached: at the goal and the optimum is (nearly) still.
  PlanStatus status = PlanStatus::kOk;
  {
    const double ep = std::sqrt(std::max(0.0, step_cost_[0]));  // not used for the test below
    (void)ep;
    kinematics::ChainState& fk = scratch_[0].fk;
    arm_.chain.forward(q0, fk);
    const double pe = (p_goal_ - fk.ee.translation()).norm();
    const double oe = (pi_d_ * math::wxyz(math::quaternion_from_rotation(fk.ee.linear()))).norm();
    double umax = 0.0;
    for (int i = 0; i < nu_; ++i) umax = std::max(umax, std::abs(x_[static_cast<std::size_t>(i)]));
    if (pe < params_.reached_pos && oe < params_.reached_ori && umax < 2e-3) {
      std::fill(tmp_.begin(), tmp_.end(), 0.0);
      double sd = 0.0;
      if (check(tmp_.data(), sd)) {
        std::fill(x_.begin(), x_.end(), 0.0);
        status = PlanStatus::kReached;
      }
    }
  }
  out.steps = params_.ch;
  out.dt = params_.ts;
  out.stamp_ns = in.now_ns;
  for (int k = 0; k < params_.ch; ++k) {
    auto& v = out.velocity[static_cast<std::size_t>(k)];
    v.fill(0.0);
    for (int j = 0; j < n_; ++j) v[static_cast<std::size_t>(j)] = x_[static_cast<std::size_t>(k * n_ + j)];
  }
  std::copy(x_.begin(), x_.end(), prev_u_.begin());
  have_prev_ = true;
  prev_stamp_ns_ = in.now_ns;
  // Prediction for a peer arm.
  auto& p = prediction_.write_buffer();
  p.steps = params_.ph;
  p.dt = params_.ts;
  p.stamp_ns = in.now_ns;
  rollout(x_.data(), q_traj_);
  for (int i = 0; i <= params_.ph; ++i) p.q[static_cast<std::size_t>(i)] = q_traj_[static_cast<std::size_t>(i)];
  prediction_.publish();
  cache_valid_ = false;
  return status;
}

}  // namespace sai::rt::nmpc
