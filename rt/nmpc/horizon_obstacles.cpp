#include "rt/nmpc/horizon_obstacles.hpp"

#include <algorithm>
#include <cmath>

namespace sai::rt::nmpc {

HorizonObstacles::HorizonObstacles(const robot::RobotModel& robot, int samples, double dt_sample)
    : robot_(robot), samples_(samples), dt_sample_(dt_sample) {
  shape_slots_.resize(kMaxObstacles);
  for (const auto& b : robot.static_boxes) {
    boxes_.push_back(Geometry::primitive_with_mirror(
        geometry::Primitive::box(b.size.x(), b.size.y(), b.size.z())));
  }
  extras_.reserve(kMaxExtra);
  extra_geoms_.reserve(kMaxExtra);
  // Room for a peer arm's capsules (16) without reallocating in connect_peer().
  const int max_obs = kMaxObstacles + static_cast<int>(boxes_.size()) + kMaxExtra + 16;
  slots_.resize(static_cast<std::size_t>(max_obs));
  poses_.resize(static_cast<std::size_t>(max_obs * samples_));
}

void HorizonObstacles::add_static_geometry(const StaticGeometry& g) {
  if (static_cast<int>(extras_.size()) < kMaxExtra) {
    extras_.push_back(g);
    extra_geoms_.push_back(Geometry::from_fcl(g.geometry));
  }
}

void HorizonObstacles::connect_peer(const robot::ArmModel& peer_arm,
                                    realtime::TripleBuffer<ArmPrediction>& peer) {
  peer_arm_ = &peer_arm;
  peer_capsules_ = make_capsules(peer_arm);
  peer_levers_ = CapsuleLevers(peer_arm, peer_capsules_);
  peer_speed_.assign(peer_capsules_.size(), 0.0);
  peer_prediction_ = &peer;
  const std::size_t max_obs = kMaxObstacles + boxes_.size() + kMaxExtra + peer_capsules_.size();
  if (slots_.size() < max_obs) {
    slots_.resize(max_obs);
    poses_.resize(max_obs * static_cast<std::size_t>(samples_));
  }
}

Eigen::Isometry3d* HorizonObstacles::add(const Geometry* g, bool is_static, double speed) noexcept {
  auto& o = slots_[static_cast<std::size_t>(count_)];
  o.geom = g;
  o.is_static = is_static;
  o.id = 0;
  o.speed = speed;
  o.peer = false;
  max_speed_ = std::max(max_speed_, speed);
  return &poses_[static_cast<std::size_t>(count_++ * samples_)];
}

void HorizonObstacles::build(const ObstacleSet& obstacles, std::int64_t now_ns) noexcept {
  count_ = 0;
  max_speed_ = 0.0;
  const double age =
      obstacles.stamp_ns != 0 ? 1e-9 * static_cast<double>(now_ns - obstacles.stamp_ns) : 0.0;
  const int n = std::clamp(obstacles.count, 0, kMaxObstacles);
  for (int l = 0; l < n; ++l) {
    const auto& o = obstacles.items[static_cast<std::size_t>(l)];
    const auto* g = shape_slots_[static_cast<std::size_t>(l)].set(o);
    if (g == nullptr) continue;
    const bool moving = o.velocity[0] != 0.0 || o.velocity[1] != 0.0 || o.velocity[2] != 0.0;
    const double speed = std::sqrt(o.velocity[0] * o.velocity[0] + o.velocity[1] * o.velocity[1] +
                                   o.velocity[2] * o.velocity[2]);
    Eigen::Isometry3d* p = add(g, !moving, std::isfinite(speed) ? speed : 1e9);
    slots_[static_cast<std::size_t>(count_ - 1)].id = o.id;
    for (int s = 0; s < samples_; ++s) p[s] = obstacle_pose(o, age + s * dt_sample_);
  }
  for (std::size_t b = 0; b < boxes_.size(); ++b) {
    Eigen::Isometry3d* p = add(&boxes_[b], true);
    for (int s = 0; s < samples_; ++s) p[s] = robot_.static_boxes[b].pose;
  }
  for (std::size_t e = 0; e < extras_.size(); ++e) {
    Eigen::Isometry3d* p = add(&extra_geoms_[e], true);
    for (int s = 0; s < samples_; ++s) p[s] = extras_[e].pose;
  }
  if (peer_prediction_ != nullptr) add_peer(now_ns);
}

void HorizonObstacles::add_peer(std::int64_t now_ns) noexcept {
  if (peer_prediction_->update()) {
    peer_pred_ = peer_prediction_->read();
    have_peer_pred_ = true;
  }
  if (!have_peer_pred_) return;
  const int first = count_;
  const int pdof = peer_arm_->chain.dof();
  const auto& pred = peer_pred_;
  // Speed bound of each peer body over its predicted (piecewise-linear) joint trajectory:
  // sum_j lever(c, j) * max_k |q_{k+1,j} - q_{k,j}| / dt (motion_bound.hpp).
  std::array<double, kinematics::kMaxDof> qdot{};
  if (pred.dt > 0.0) {
    for (int k = 0; k < pred.steps; ++k) {
      for (int j = 0; j < pdof; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        const double v = std::abs(pred.q[static_cast<std::size_t>(k + 1)][uj] -
                                  pred.q[static_cast<std::size_t>(k)][uj]) /
                         pred.dt;
        qdot[uj] = std::max(qdot[uj], std::isfinite(v) ? v : 1e9);
      }
    }
  }
  for (std::size_t c = 0; c < peer_capsules_.size(); ++c) {
    peer_speed_[c] = peer_levers_.motion(static_cast<int>(c), qdot.data());
    add(peer_capsules_[c].shape.get(), false, peer_speed_[c]);
    slots_[static_cast<std::size_t>(count_ - 1)].peer = true;
  }
  hal::JointArray q{};
  for (int s = 0; s < samples_; ++s) {
    // The peer's plan step at this sample's time: linear interpolation, held at both ends.
    const double t = 1e-9 * static_cast<double>(now_ns - pred.stamp_ns) + s * dt_sample_;
    double x = pred.dt > 0 ? t / pred.dt : 0.0;
    x = std::clamp(x, 0.0, static_cast<double>(pred.steps));
    const int k0 = std::min(static_cast<int>(x), std::max(pred.steps - 1, 0));
    const int k1 = std::min(k0 + 1, pred.steps);
    const double f = std::clamp(x - k0, 0.0, 1.0);
    for (int j = 0; j < pdof; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      q[uj] = (1 - f) * pred.q[static_cast<std::size_t>(k0)][uj] +
              f * pred.q[static_cast<std::size_t>(k1)][uj];
    }
    peer_arm_->chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(pdof)),
                             peer_fk_);
    for (std::size_t c = 0; c < peer_capsules_.size(); ++c) {
      poses_[static_cast<std::size_t>((first + static_cast<int>(c)) * samples_ + s)] =
          capsule_pose(peer_fk_, peer_capsules_[c]);
    }
  }
}

}  // namespace sai::rt::nmpc
