// FCL collision model shared by the NMPC-MP planner, its independent plan check, the benchmark's
// clearance monitor and the RRT-Connect baseline: robot capsules (fcl::Capsule placed by FK),
// obstacle shapes in preallocated slots (sphere / box / capsule / cylinder, resized in place so
// a planning step allocates nothing), and extra geometry (meshes, OctoMaps) from scene files.
// Signed distance: fcl::distance with enable_signed_distance (GJK, EPA when penetrating, via
// libccd), witness points in the world frame.
#pragma once

#include <memory>
#include <span>
#include <vector>

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/distance.h>
#include <Eigen/Geometry>

#include "hal/types.hpp"
#include "rt/plan/targets.hpp"
#include "shared/kinematics/chain.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt::nmpc {

// A robot capsule: fcl::Capsule (centred, along local z) and its pose in its link's frame.
struct CapsuleGeom {
  int link = 0;
  Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
  std::shared_ptr<fcl::Capsuled> shape;
};

std::vector<CapsuleGeom> make_capsules(const robot::ArmModel& arm);
inline Eigen::Isometry3d capsule_pose(const kinematics::ChainState& s, const CapsuleGeom& c) {
  return s.link[static_cast<std::size_t>(c.link)] * c.local;
}

// One slot per obstacle of an ObstacleSet: the four primitive shapes, resized in place.
class ShapeSlot {
 public:
  ShapeSlot();
  // Geometry for `o` (sizes clamped to >= 1e-4), or null if the shape is unknown.
  const fcl::CollisionGeometryd* set(const Obstacle& o) noexcept;

 private:
  std::shared_ptr<fcl::Sphered> sphere_;
  std::shared_ptr<fcl::Boxd> box_;
  std::shared_ptr<fcl::Capsuled> capsule_;
  std::shared_ptr<fcl::Cylinderd> cylinder_;
};

// Pose of obstacle `o` predicted dt seconds after its stamp (linear velocity, constant rotation).
Eigen::Isometry3d obstacle_pose(const Obstacle& o, double dt) noexcept;

// Signed distance between two geometries (negative: penetration depth) with the witness points
// pa on a and pb on b (world frame). Uses the solver settings of the whole project.
double signed_distance(const fcl::CollisionGeometryd* a, const Eigen::Isometry3d& ta,
                       const fcl::CollisionGeometryd* b, const Eigen::Isometry3d& tb,
                       Eigen::Vector3d& pa, Eigen::Vector3d& pb) noexcept;

// Lower bound on the distance between two geometries from their bounding spheres (FCL's local
// AABB centre and radius; computeLocalAABB() must have run): a cheap screen before FCL.
inline double sphere_bound(const fcl::CollisionGeometryd* a, const Eigen::Isometry3d& ta,
                           const fcl::CollisionGeometryd* b, const Eigen::Isometry3d& tb) noexcept {
  const Eigen::Vector3d ca = ta * a->aabb_center;
  const Eigen::Vector3d cb = tb * b->aabb_center;
  return (ca - cb).norm() - a->aabb_radius - b->aabb_radius;
}

// Extra static geometry (mesh, OctoMap, ...) with its world pose.
struct StaticGeometry {
  std::shared_ptr<const fcl::CollisionGeometryd> geometry;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
};

// Independent clearance measurement for a whole robot (all arms): the minimum signed distance
// between any robot capsule and any obstacle (ObstacleSet predicted to time t, static boxes,
// extra geometry) and between capsules of different arms. Used by sai-bench and the tests to
// measure what was really executed; shares no state with a planner.
class ClearanceMonitor {
 public:
  explicit ClearanceMonitor(const robot::RobotModel& robot);
  void add_geometry(const StaticGeometry& g) { extras_.push_back(g); }
  // q[a]: joint positions of arm a (size robot.arms.size()). dt: seconds since obstacles' stamp.
  double min_distance(std::span<const hal::JointArray> q, const ObstacleSet& obstacles,
                      double dt) noexcept;
  // Only arm `arm` against the world and the other arms.
  double min_distance_arm(int arm, std::span<const hal::JointArray> q, const ObstacleSet& obstacles,
                          double dt) noexcept;

 private:
  const robot::RobotModel& robot_;
  std::vector<std::vector<CapsuleGeom>> capsules_;
  std::vector<std::shared_ptr<fcl::Boxd>> boxes_;
  std::vector<StaticGeometry> extras_;
  std::vector<ShapeSlot> slots_;
  std::vector<kinematics::ChainState> fk_;
};

}  // namespace sai::rt::nmpc
