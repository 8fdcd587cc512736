// Test / benchmark access to NmpcPlanner's internals (its friend): set one problem up and call
// its parts directly, without a plan() step. Not for production code.
#pragma once

#include <span>
#include <utility>

#include "rt/nmpc/nmpc_planner.hpp"

namespace sai::rt::nmpc {

class NmpcPlannerTestAccess {
 public:
  explicit NmpcPlannerTestAccess(NmpcPlanner& p) : p_(p) {}

  // What plan() does before solving: state q0 with commanded velocity v0, goal, obstacles seen
  // at now_ns; `guess` (size variables()) replaces the initial guess.
  void prepare(std::span<const double> q0, std::span<const double> v0, const GoalPose& goal,
               const ObstacleSet& obstacles, std::int64_t now_ns,
               std::span<const double> guess = {}) {
    p_.prepare(q0, v0, goal, obstacles, now_ns, guess);
  }
  // Cost (eq. 4.51) and gradient (eq. 4.56) at U; grad may be null.
  double cost(const double* u, double* grad) { return p_.problem_.cost(u, grad); }
  // Constraint values (size num_constraints()) and gradients (row-major, m x variables()).
  void constraints(const double* u, double* g, double* grad) {
    p_.problem_.constraints(u, g, grad);
  }
  int num_constraints() const { return p_.problem_.constraints_size(); }
  std::span<const double> guess() const { return std::as_const(p_.problem_).guess(); }
  double max_violation(const double* u) { return p_.problem_.max_violation(u); }
  // Restoration on the prepared guess; true if the result is feasible (it replaces the guess).
  bool restore() { return p_.solver_.restore(p_.stats_); }
  // Independent check of U from the prepared state; min signed distance into min_sd.
  bool check(const double* u, double& min_sd) {
    return p_.check_.check(p_.problem_.q0(), &p_.exec_, u, min_sd);
  }
  // The goal a step with input `in` plans toward (global guidance: a waypoint), as plan() does.
  const GoalPose& guide(const GoalPose& goal, const PlannerInput& in, std::span<const double> q0) {
    return p_.guide(goal, in, q0);
  }
  const NmpcStepStats& stats() const { return p_.stats_; }
  // One SLSQP solve from the prepared guess, result in `u` (size variables()).
  bool solve(double* u) { return p_.solver_.solve(u, p_.stats_); }

 private:
  NmpcPlanner& p_;
};

}  // namespace sai::rt::nmpc
