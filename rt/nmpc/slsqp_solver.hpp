// SlsqpSolver: NLopt's SLSQP on a HorizonProblem, with
//  * diagonal scaling: SLSQP works on y = d * U with d_k^2 ~ the cost Hessian's diagonal for
//    input k (docs/nmpc.md "Solver scaling"; its BFGS matrix restarts at the identity in every
//    solve), bounds, gradients and Jacobians mapped, the problem itself evaluated in U;
//  * the best feasible iterate (violation within inner_margin / 2) as the result, not NLopt's
//    last point;
//  * restoration (eq. 4.70): SLSQP with a constant cost until an iterate is feasible;
//  * budgets: max_iterations (restore_iterations) evaluations decide the result; time_budget_ms
//    is a safety cap in the planner thread's CPU time (time the thread is preempted does not
//    count, so a loaded machine does not change the result; on the RT core CPU time ~ wall
//    time), checked at every evaluation, per solve and per plan step (later solves of a step
//    get what is left). A run the cap stopped is reported (NmpcStepStats::time_capped).
// NLopt allocates inside every nlopt_optimize (planner thread, not the servo).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "rt/nmpc/horizon_problem.hpp"
#include "rt/nmpc/nmpc_params.hpp"
#include "rt/nmpc/nmpc_stats.hpp"

struct nlopt_opt_s;

namespace sai::rt::nmpc {

class SlsqpSolver {
 public:
  SlsqpSolver(const NmpcParams& params, HorizonProblem& problem, int dof);
  ~SlsqpSolver();
  SlsqpSolver(const SlsqpSolver&) = delete;
  SlsqpSolver& operator=(const SlsqpSolver&) = delete;

  // The clock of the cap: this thread's CPU time (ns).
  static std::int64_t cap_clock_ns() noexcept;
  // The cap deadline of the whole plan step on cap_clock_ns() (0: none).
  void set_step_deadline(std::int64_t ns) noexcept { step_deadline_ns_ = ns; }
  // Restoration from the problem's guess; on success the feasible iterate replaces the guess.
  bool restore(NmpcStepStats& stats) noexcept;
  // Restoration if the guess is infeasible, then the main solve from the guess; the best feasible
  // iterate goes to u (size variables()). False: no feasible iterate.
  bool solve(double* u, NmpcStepStats& stats) noexcept;

 private:
  int run(nlopt_opt_s* opt, bool restoration, double* x, int max_eval) noexcept;
  void unscale(const double* y) noexcept;
  void record_if_feasible(const double* x, double f) noexcept;
  static double cost_cb(unsigned n, const double* y, double* grad, void* data);
  static double zero_cb(unsigned n, const double* y, double* grad, void* data);
  static void cons_cb(unsigned m, double* result, unsigned n, const double* y, double* grad,
                      void* data);

  const NmpcParams& params_;
  HorizonProblem& problem_;
  int nu_;
  nlopt_opt_s* opt_ = nullptr;
  nlopt_opt_s* restore_opt_ = nullptr;
  std::vector<double> x_, best_x_, tol_;
  std::vector<double> scale_, unscaled_, slb_, sub_;
  double best_cost_ = 0.0;
  bool have_best_ = false;
  int evals_ = 0;
  bool restoring_ = false;
  bool capped_ = false;  // the deadline stopped the current run
  std::int64_t deadline_ns_ = 0;
  std::int64_t step_deadline_ns_ = 0;
};

}  // namespace sai::rt::nmpc
