// OMPL RRT-Connect baseline (issue 3 §3) with the same FCL collision model as NMPC-MP (and its
// self-collision pairs, robot YAML self_collision:): for each
// goal of a single-arm scene, an inverse-kinematics goal configuration (damped least squares,
// random restarts, collision-free) and an RRT-Connect joint-space path from the previous goal's
// configuration; repeated over seeds (repeat r uses seed + r). Deterministic: the IK restarts, the
// sampler and the planner are seeded (rt/nmpc/ompl_seeded.hpp) and the search ends at the first
// exact solution or after max_checks validity checks; the same scene and options give the same
// paths in every process. Still wall clock: plan_ms (measured, reported) and the timeout_s cap,
// which a search within max_checks does not reach (`capped` says when it did; then the result
// may differ from run to run). Obstacles are taken at their t = 0 poses (a moving obstacle is
// frozen there: the baseline plans once, offline).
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
  long checks = 0;             // validity checks the search used
  bool capped = false;         // the wall-clock cap ended the search (not deterministic)
  std::vector<double> q_goal;  // the goal configuration (empty: none found)
};

struct RrtOptions {
  int repeats = 5;
  double timeout_s = 5.0;    // wall-clock cap only
  long max_checks = 200000;  // validity checks per goal: the budget that ends a failed search
  unsigned seed = 1;
  double th = 0.02;
};

std::vector<RrtGoalResult> run_rrtconnect(const robot::RobotModel& robot,
                                          const rt::nmpc::Scene& scene, const RrtOptions& options);

}  // namespace sai::bench
