// Closed-loop scene runner on a virtual clock (sai-bench plan and the NMPC tests; a test fixture,
// not production code): per arm a ServoLoop at the
// servo rate and a PlannerThread stepped at the scene's planner rate, driving a hal::Arm (the
// sim arm) whose clock is `now_ns`. No sleeping: time advances by one servo period per cycle;
// each planning step is timed with the real clock. Measures what was executed: end-effector path
// length per goal, final errors, success, the clearance (min signed distance - TH, by an
// independent ClearanceMonitor) and joint-limit excursions.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <span>
#include <vector>

#include "hal/arm.hpp"
#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/scene.hpp"
#include "rt/plan/planner.hpp"
#include "rt/servo/safety.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt::nmpc {

struct ClosedLoopArm {
  hal::Arm* hal = nullptr;
  Planner* planner = nullptr;
};

struct GoalMetrics {
  int arm = 0;
  bool success = false;
  double straight_m = 0.0;
  double length_m = 0.0;
  double path_normalized = 0.0;  // length / straight (0 if straight < 1 cm)
  double pos_sq_err = 0.0;
  double quat_sq_err = 0.0;  // |Pi_d xi|^2 (eq. 4.46)
  // s from the goal's issue to the first servo cycle within the scene's tolerances (pos_tol,
  // ori_tol); -1: never.
  double time_to_goal_s = -1.0;
};

struct ClosedLoopResult {
  std::vector<GoalMetrics> goals;
  std::vector<double> plan_ms;      // every planning step, real clock (wall)
  std::vector<double> plan_cpu_ms;  // the same steps, CPU time of the calling thread
  std::vector<int> iterations;      // per planning step (if the planner reports them)
  double min_clearance_m = 1e9;     // min over the run of (signed distance - TH)
  // min over the run of (self-collision pair distance - margin_m), ClearanceMonitor::
  // min_self_clearance (+inf: no self pairs)
  double min_self_clearance_m = 1e9;
  double mean_joint_velocity = 0.0;
  int plan_failures = 0;
  int plan_steps = 0;
  bool limit_violation = false;
  bool faulted = false;
  std::vector<SafetyState> final_state;
  std::vector<Reason> final_reason;
  int holds = 0;
  // FNV-1a over the bytes of every arm's executed joint positions at every servo cycle: equal
  // hashes = bit-identical trajectories (determinism checks across runs).
  std::uint64_t trajectory_hash = 0;
  double success_rate() const;
  double mean_path_normalized() const;
  // Mean time_to_goal_s over the goals that ended in success (0 if none).
  double mean_time_to_goal() const;
};

struct ClosedLoopOptions {
  double th = 0.02;             // TH for the clearance figure
  double clearance_dt = 0.005;  // s between clearance samples
  // Called after every planning step with (arm, planner): e.g. to read NmpcPlanner stats.
  std::function<int(int, Planner&)> iterations;
  std::FILE* trace = nullptr;  // clearance samples as text lines (debugging)
};

ClosedLoopResult run_closed_loop(const robot::RobotModel& robot, const Scene& scene,
                                 std::span<ClosedLoopArm> arms, std::int64_t& now_ns,
                                 ClearanceMonitor& monitor, const ClosedLoopOptions& options);

}  // namespace sai::rt::nmpc
