// HorizonObstacles: every obstacle one NMPC-MP step plans against, with its pose at each check
// sample s of the horizon (t = s * ts / check_substeps after the planning time; the model step
// i is sample i * check_substeps). Obstacles are, in this order: the ObstacleSet's primitives
// (predicted from their velocities, age counted from the set's stamp), the robot's static boxes
// (Movo torso), extra static geometry (meshes, OctoMaps) and, once a peer arm is connected, the
// peer's capsules at the poses its last accepted plan predicts (Fig. 4.6), interpolated linearly
// in joint space between the plan's steps and held at its ends.
// Allocation: only in the constructor, add_static_geometry() and connect_peer(); build() is
// allocation-free (planner thread).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/motion_bound.hpp"
#include "shared/realtime/triple_buffer.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt::nmpc {

// A planned joint trajectory, published after every accepted plan for a peer arm's planner:
// q[k] at stamp + k * dt, k = 0..steps.
struct ArmPrediction {
  int steps = 0;
  double dt = 0.0;
  std::int64_t stamp_ns = 0;
  std::array<hal::JointArray, kMaxPlanSteps + 1> q{};
};

class HorizonObstacles {
 public:
  // samples: poses per obstacle (ph * check_substeps + 1), dt_sample seconds apart.
  HorizonObstacles(const robot::RobotModel& robot, int samples, double dt_sample);

  // Before planning starts (allocate). At most kMaxExtra extra geometries; more are ignored.
  static constexpr int kMaxExtra = 16;
  void add_static_geometry(const StaticGeometry& g);
  void connect_peer(const robot::ArmModel& peer_arm, realtime::TripleBuffer<ArmPrediction>& peer);

  // The obstacles at `now_ns`: reads the peer's latest prediction (if any). Unknown primitive
  // shapes are left out (the planner refuses those sets before calling this).
  void build(const ObstacleSet& obstacles, std::int64_t now_ns) noexcept;

  int count() const noexcept { return count_; }
  // Upper bound of count() (sizes the planner's pair lists).
  int capacity() const noexcept { return static_cast<int>(slots_.size()); }
  int samples() const noexcept { return samples_; }
  const Geometry* geometry(int l) const noexcept {
    return slots_[static_cast<std::size_t>(l)].geom;
  }
  // Obstacle id of slot l (ObstacleSet items; 0 for boxes, extras and the peer arm).
  std::uint32_t id(int l) const noexcept { return slots_[static_cast<std::size_t>(l)].id; }
  // Static: does not move over the horizon (set primitives with zero velocity, boxes, extras).
  bool is_static(int l) const noexcept { return slots_[static_cast<std::size_t>(l)].is_static; }
  const Eigen::Isometry3d& pose(int l, int sample) const noexcept {
    return poses_[static_cast<std::size_t>(l * samples_ + sample)];
  }
  // Bound on the speed (m/s) of any point of obstacle l: |v| for a set primitive (it moves
  // without turning), 0 for static geometry, and for a peer body sum_j lever(c, j) max|qdot_j|
  // over the peer's predicted trajectory (motion_bound.hpp). max_speed(): over all.
  double speed(int l) const noexcept { return slots_[static_cast<std::size_t>(l)].speed; }
  // Obstacle l moves linearly without turning between samples (set primitives, static geometry),
  // so its pose between two samples is their linear interpolation (pose_between()); a peer body
  // is not (it turns with the peer's joints).
  bool linear(int l) const noexcept { return !slots_[static_cast<std::size_t>(l)].peer; }
  // The pose of a linear obstacle at fraction f in [0, 1] from sample s to s + 1.
  Eigen::Isometry3d pose_between(int l, int s, double f) const noexcept {
    if (s + 1 >= samples_ || f <= 0.0) return pose(l, s);
    Eigen::Isometry3d t = pose(l, s);
    t.translation() += f * (pose(l, s + 1).translation() - t.translation());
    return t;
  }
  double max_speed() const noexcept { return max_speed_; }
  double dt_sample() const noexcept { return dt_sample_; }
  // The peer arm's joint positions at the start of its last prediction (null before one).
  const hal::JointArray* peer_now() const noexcept {
    return have_peer_pred_ ? &peer_pred_.q[0] : nullptr;
  }

 private:
  struct Slot {
    const Geometry* geom = nullptr;
    bool is_static = false;
    std::uint32_t id = 0;
    double speed = 0.0;
    bool peer = false;
  };
  Eigen::Isometry3d* add(const Geometry* g, bool is_static, double speed = 0.0) noexcept;
  void add_peer(std::int64_t now_ns) noexcept;

  const robot::RobotModel& robot_;
  int samples_;
  double dt_sample_;
  std::vector<ShapeSlot> shape_slots_;  // [kMaxObstacles]
  std::vector<Geometry> boxes_;         // the robot's static boxes (primitives)
  std::vector<StaticGeometry> extras_;
  std::vector<Geometry> extra_geoms_;  // [kMaxExtra] reserved: FCL geometry of extras_
  std::vector<Slot> slots_;
  std::vector<Eigen::Isometry3d> poses_;  // [obstacle * samples_ + sample]
  int count_ = 0;
  double max_speed_ = 0.0;
  // Peer arm.
  const robot::ArmModel* peer_arm_ = nullptr;
  std::vector<CapsuleGeom> peer_capsules_;
  CapsuleLevers peer_levers_;
  std::vector<double> peer_speed_;  // [peer body] m/s, this build()'s bound
  realtime::TripleBuffer<ArmPrediction>* peer_prediction_ = nullptr;
  ArmPrediction peer_pred_{};
  bool have_peer_pred_ = false;
  kinematics::ChainState peer_fk_;
};

}  // namespace sai::rt::nmpc
