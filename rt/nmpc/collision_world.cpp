#include "rt/nmpc/collision_world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sai::rt::nmpc {

std::vector<CapsuleGeom> make_capsules(const robot::ArmModel& arm) {
  std::vector<CapsuleGeom> out;
  for (const auto& c : arm.capsules) {
    CapsuleGeom g;
    g.link = c.link;
    const Eigen::Vector3d d = c.p1 - c.p0;
    const double len = d.norm();
    g.local = Eigen::Isometry3d::Identity();
    g.local.translation() = 0.5 * (c.p0 + c.p1);
    if (len > 1e-12) {
      g.local.linear() =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d / len).toRotationMatrix();
    }
    g.shape = std::make_shared<fcl::Capsuled>(c.radius, std::max(len, 1e-9));
    g.shape->computeLocalAABB();  // aabb_center / aabb_radius feed the bounding-sphere screen
    out.push_back(g);
  }
  return out;
}

ShapeSlot::ShapeSlot()
    : sphere_(std::make_shared<fcl::Sphered>(0.1)),
      box_(std::make_shared<fcl::Boxd>(0.1, 0.1, 0.1)),
      capsule_(std::make_shared<fcl::Capsuled>(0.1, 0.1)),
      cylinder_(std::make_shared<fcl::Cylinderd>(0.1, 0.1)) {}

const fcl::CollisionGeometryd* ShapeSlot::set(const Obstacle& o) noexcept {
  auto pos = [](double v) { return std::isfinite(v) ? std::max(v, 1e-4) : 1e-4; };
  switch (o.shape) {
    case ObstacleShape::kSphere:
      sphere_->radius = pos(o.size[0]);
      sphere_->computeLocalAABB();
      return sphere_.get();
    case ObstacleShape::kBox:
      box_->side = Eigen::Vector3d(pos(o.size[0]), pos(o.size[1]), pos(o.size[2]));
      box_->computeLocalAABB();
      return box_.get();
    case ObstacleShape::kCapsule:
      capsule_->radius = pos(o.size[0]);
      capsule_->lz = pos(o.size[1]);
      capsule_->computeLocalAABB();
      return capsule_.get();
    case ObstacleShape::kCylinder:
      cylinder_->radius = pos(o.size[0]);
      cylinder_->lz = pos(o.size[1]);
      cylinder_->computeLocalAABB();
      return cylinder_.get();
  }
  return nullptr;
}

Eigen::Isometry3d obstacle_pose(const Obstacle& o, double dt) noexcept {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  Eigen::Quaterniond q(o.orientation[0], o.orientation[1], o.orientation[2], o.orientation[3]);
  if (q.norm() < 1e-9) q = Eigen::Quaterniond::Identity();
  t.linear() = q.normalized().toRotationMatrix();
  t.translation() =
      Eigen::Vector3d(o.position[0] + o.velocity[0] * dt, o.position[1] + o.velocity[1] * dt,
                      o.position[2] + o.velocity[2] * dt);
  return t;
}

double signed_distance(const fcl::CollisionGeometryd* a, const Eigen::Isometry3d& ta,
                       const fcl::CollisionGeometryd* b, const Eigen::Isometry3d& tb,
                       Eigen::Vector3d& pa, Eigen::Vector3d& pb) noexcept {
  fcl::DistanceRequestd req;
  req.enable_nearest_points = true;
  req.enable_signed_distance = true;
  req.gjk_solver_type = fcl::GST_LIBCCD;
  fcl::DistanceResultd res;
  double d = 0.0;
  try {
    d = fcl::distance(a, ta, b, tb, req, res);
  } catch (...) {
    pa = ta.translation();
    pb = tb.translation();
    return -1.0;  // treat a failed query as a collision (conservative)
  }
  pa = res.nearest_points[0];
  pb = res.nearest_points[1];
  if (!std::isfinite(d)) return -1.0;
  return d;
}

ClearanceMonitor::ClearanceMonitor(const robot::RobotModel& robot) : robot_(robot) {
  for (const auto& a : robot.arms) capsules_.push_back(make_capsules(a));
  for (const auto& b : robot.static_boxes) {
    boxes_.push_back(std::make_shared<fcl::Boxd>(b.size.x(), b.size.y(), b.size.z()));
    boxes_.back()->computeLocalAABB();
  }
  slots_.resize(kMaxObstacles);
  fk_.resize(robot.arms.size());
}

double ClearanceMonitor::min_distance(std::span<const hal::JointArray> q,
                                      const ObstacleSet& obstacles, double dt) noexcept {
  double best = std::numeric_limits<double>::infinity();
  for (int a = 0; a < static_cast<int>(robot_.arms.size()); ++a) {
    best = std::min(best, min_distance_arm(a, q, obstacles, dt));
  }
  return best;
}

double ClearanceMonitor::min_distance_arm(int arm, std::span<const hal::JointArray> q,
                                          const ObstacleSet& obstacles, double dt) noexcept {
  const auto na = robot_.arms.size();
  for (std::size_t a = 0; a < na && a < q.size(); ++a) {
    const auto& ch = robot_.arms[a].chain;
    ch.forward(std::span<const double>(q[a].data(), static_cast<std::size_t>(ch.dof())), fk_[a]);
  }
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d pa;
  Eigen::Vector3d pb;
  const auto ua = static_cast<std::size_t>(arm);
  for (const auto& c : capsules_[ua]) {
    const Eigen::Isometry3d tc = capsule_pose(fk_[ua], c);
    for (int l = 0; l < obstacles.count && l < kMaxObstacles; ++l) {
      const auto& o = obstacles.items[static_cast<std::size_t>(l)];
      const auto* g = slots_[static_cast<std::size_t>(l)].set(o);
      // An unknown shape fails closed: its distance is unknown, so it counts as a collision.
      if (g == nullptr) return -std::numeric_limits<double>::infinity();
      best = std::min(best, signed_distance(c.shape.get(), tc, g, obstacle_pose(o, dt), pa, pb));
    }
    for (std::size_t b = 0; b < boxes_.size(); ++b) {
      best = std::min(best, signed_distance(c.shape.get(), tc, boxes_[b].get(),
                                            robot_.static_boxes[b].pose, pa, pb));
    }
    for (const auto& e : extras_) {
      best = std::min(best, signed_distance(c.shape.get(), tc, e.geometry.get(), e.pose, pa, pb));
    }
    for (std::size_t o = 0; o < na && o < q.size(); ++o) {
      if (o == ua) continue;
      for (const auto& c2 : capsules_[o]) {
        best = std::min(best, signed_distance(c.shape.get(), tc, c2.shape.get(),
                                              capsule_pose(fk_[o], c2), pa, pb));
      }
    }
  }
  return best;
}

}  // namespace sai::rt::nmpc
