// OMPL RRT-Connect baseline (issue 3 §3) with the same FCL collision model as NMPC-MP (and its
// self-collision pairs, robot YAML self_collision:): for each
// goal of a single-arm scene, an inverse-kinematics goal configuration (damped least squares,
// random restarts, collision-free) and an RRT-Connect joint-space path from the previous goal's
// configuration, timed with the real clock; repeated over seeds.
#pragma once

#include <vector>

#include "rt/nmpc/scene.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::bench {

struct RrtGoalResult {
  bool success = false;
  double plan_ms = 0.0;
  double path_normalized = 0.0;
  double pos_sq_err = 0.0;
  double quat_sq_err = 0.0;
  double min_clearance_m = 0.0;
};

struct RrtOptions {
  int repeats = 5;
  double timeout_s = 5.0;
  double th = 0.02;
  bool simplify = false;
};

std::vector<RrtGoalResult> run_rrtconnect(const robot::RobotModel& robot,
                                          const rt::nmpc::Scene& scene, const RrtOptions& options);

}  // namespace sai::bench
