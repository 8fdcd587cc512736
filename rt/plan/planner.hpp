// Planner: one planning step for one arm, called by the PlannerThread at the planning rate.
// Implementations: RmrcPlanner (resolved-rate pseudo-inverse, no obstacles; eq. 2.19) and the
// NMPC-MP planner in rt/nmpc. A planner preallocates everything in its constructor; plan() must
// not allocate and must return within its time budget.
#pragma once

#include <cstdint>

#include "rt/plan/plan_horizon.hpp"
#include "rt/plan/targets.hpp"
#include "rt/servo/servo_loop.hpp"

namespace sai::rt {

struct PlannerInput {
  std::int64_t now_ns = 0;
  const ServoSnapshot* state = nullptr;    // latest servo snapshot of this arm
  const GoalPose* goal = nullptr;          // null: no goal yet
  const ObstacleSet* obstacles = nullptr;  // never null (may be empty)
};

enum class PlanStatus : std::uint8_t {
  kOk = 0,   // `out` holds a new, checked plan
  kNoGoal,   // nothing to do
  kReached,  // at the goal: `out` holds a zero plan
  kFailed,   // no acceptable plan this step (the previous one may continue if still valid)
};

const char* to_string(PlanStatus s);

class Planner {
 public:
  virtual ~Planner() = default;
  virtual PlanStatus plan(const PlannerInput& in, Plan& out) noexcept = 0;
  virtual const char* name() const noexcept = 0;
  // Why the last kFailed step failed: a static string (e.g. NMPC's "goal-in-collision",
  // "infeasible", "check-failed", "time-cap"), valid until the next plan() call.
  virtual const char* failure_reason() const noexcept { return "failed"; }
  // The planned horizon of the plan the last plan() returned (kOk / kReached): rollout, EE
  // positions, stage costs, clearances, decimated to kMaxHorizonPoints (plan_horizon.hpp). Called
  // by the PlannerThread right after such a step, at most at its horizon rate; must not allocate
  // in our code. False: this planner has no horizon (RMRC).
  virtual bool horizon(PlannedHorizon& out) noexcept {
    (void)out;
    return false;
  }
};

}  // namespace sai::rt
