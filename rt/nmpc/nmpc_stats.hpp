// What one NMPC-MP step reports: its failure reason and solver statistics.
#pragma once

#include <cstdint>

namespace sai::rt::nmpc {

enum class FailureReason : std::uint8_t {
  kNone = 0,
  kBadInput,         // missing or non-finite state / goal
  kGoalInCollision,  // goal position within TH of a static obstacle
  kInfeasible,       // no feasible iterate (restoration failed too)
  kCheckFailed,      // the independent check rejected the solution (and the fallback)
  kUnknownObstacle,  // an obstacle of unknown shape: no plan can be checked against it
};
const char* to_string(FailureReason r);

struct NmpcStepStats {
  int evaluations = 0;            // SLSQP evaluations (cost + gradient) of the main solve
  int restore_evaluations = 0;    // of the restoration solve
  int constraints = 0;            // collision + linear constraints handed to SLSQP
  int collision_constraints = 0;  // groups of obstacle and self pairs
  int self_constraints = 0;       // of those, groups with a self-collision pair
  bool warm = false;              // started from the shifted previous solution
  bool restored = false;          // restoration ran
  bool rescreened = false;        // second solve after the check found unscreened pairs
  bool guess_feasible = false;
  bool time_capped = false;  // the time cap (time_budget_ms, CPU time) cut a solve short
  double cost = 0.0;
  double min_sd = 0.0;       // minimum signed distance to obstacles over the checked horizon
  double min_self_sd = 0.0;  // minimum self-collision distance over it (+inf: no pairs)
  double solve_ms = 0.0;
  FailureReason failure = FailureReason::kNone;
  // Where the last check of the step failed: a planned sample index, -2 the executed trajectory
  // (PlanCheck::failed_sample), -1 none.
  int check_failed_at = -1;
  int check_bisections = 0;  // the last check's midpoint evaluations
  // Global guidance (issue 20 §4): this step planned toward a waypoint of a global path (index),
  // and whether it asked the guidance for a new path (a stall) / applied a new one.
  bool guided = false;
  int waypoint = -1;
  bool guidance_requested = false;
  bool guidance_applied = false;
  bool guidance_failed = false;  // a requested path came back without a solution
  double guidance_ms = 0.0;      // the global planner's wall time of the path applied / failed
  // Why it failed (guidance_failed): "goal-ik", "budget", "timeout", "start-in-collision".
  char guidance_reason[48] = {};
  int nlopt_result = 0;
};

}  // namespace sai::rt::nmpc
