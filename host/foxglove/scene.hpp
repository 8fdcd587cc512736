// SceneBuilder: the arm in 3-D for Foxglove (issue 19 §2), shared by the live WebSocket server
// and the recorder so that a recording shows what the live view shows. From a RobotState it makes
//   foxglove.FrameTransforms: world -> <arm>/link0 (the chain base) -> <arm>/link1 ... ->
//                             <arm>/link<dof> -> <arm>/ee, by the robot model's FK
//   foxglove.SceneUpdate:     delete-all, then per arm "<arm>/capsules" (each collision capsule
//                             as a cylinder and two end spheres, frame "world") and per obstacle
//                             of the last ObstacleSets "obstacle/[<arm>/]<id>" (sphere, box,
//                             capsule, cylinder), and per arm with a recent planned horizon
//                             (PlanHorizon, at most horizon_max_age_ns old) "<arm>/plan": the
//                             planned end-effector path as a line strip, a sphere at its end
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "foxglove/FrameTransforms.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "proto/codec.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::host::foxglove {

// The FileDescriptorSet (binary) of `d`'s file and its imports: a channel's protobuf schema.
std::string descriptor_set(const google::protobuf::Descriptor* d);

class SceneBuilder {
 public:
  explicit SceneBuilder(robot::RobotModel model);
  // An ObstacleSet sai-host accepted: replaces that arm's set (empty arm: every arm's).
  void set_obstacles(const v1::ObstacleSet& set);
  // NMPC-MP's planned horizon of one arm (replaces that arm's), received at log_ns.
  void set_horizon(const v1::PlanHorizon& horizon, std::int64_t log_ns);
  static constexpr std::int64_t kHorizonMaxAgeNs = 1'000'000'000;
  // False (outputs untouched) when no arm of the state matches the model (name and dof).
  bool build(const v1::RobotState& state, std::int64_t stamp_ns, ::foxglove::FrameTransforms& tf,
             ::foxglove::SceneUpdate& scene);

 private:
  robot::RobotModel model_;
  std::vector<kinematics::ChainState> fk_;
  std::map<std::string, v1::ObstacleSet> obstacles_;
  std::map<std::string, std::pair<v1::PlanHorizon, std::int64_t>> horizons_;  // + log_ns
};

}  // namespace sai::host::foxglove
