#include "rt/nmpc/slsqp_solver.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>

#include <nlopt.h>

#include "rt/nmpc/nmpc_stats.hpp"
#include "rt/nmpc/shooting.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::rt::nmpc {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

SlsqpSolver::SlsqpSolver(const NmpcParams& params, HorizonProblem& problem, int dof)
    : params_(params), problem_(problem), nu_(problem.variables()) {
  const auto nu = static_cast<std::size_t>(nu_);
  x_.assign(nu, 0.0);
  best_x_.assign(nu, 0.0);
  tol_.assign(
      static_cast<std::size_t>(params_.max_constraints + 2 * dof * (params_.ph + params_.ch)), 0.0);
  // y_k = d_k u_k with d_k^2 ~ the cost Hessian's diagonal for input k: 2 R_bar_k plus the pose
  // terms through S_U (eq. 4.48) with a nominal |J|^2 of 0.1 m^2 (position) / 0.25 (quaternion).
  scale_.assign(nu, 1.0);
  unscaled_.assign(nu, 0.0);
  slb_.assign(nu, 0.0);
  sub_.assign(nu, 0.0);
  for (int k = 0; k < params_.ch; ++k) {
    const double nweight = static_cast<double>(params_.ph - params_.ch + 1);
    double h = 2.0 * params_.r * (k == params_.ch - 1 ? nweight : 1.0);
    for (int i = 1; i <= params_.ph; ++i) {
      const double c = params_.ts * shooting_coef(i, k, params_.ch);
      const bool term = i == params_.ph;
      h += 2.0 * c * c *
           (0.1 * (term ? params_.pf_pos : params_.q_pos) +
            0.25 * (term ? params_.pf_quat : params_.q_quat));
    }
    const double d = std::sqrt(std::max(h, 1e-6));
    for (int j = 0; j < dof; ++j) scale_[static_cast<std::size_t>(k * dof + j)] = d;
  }
  opt_ = nlopt_create(NLOPT_LD_SLSQP, static_cast<unsigned>(nu_));
  restore_opt_ = nlopt_create(NLOPT_LD_SLSQP, static_cast<unsigned>(nu_));
}

std::int64_t SlsqpSolver::cap_clock_ns() noexcept {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000LL + t.tv_nsec;
}

SlsqpSolver::~SlsqpSolver() {
  if (opt_ != nullptr) nlopt_destroy(opt_);
  if (restore_opt_ != nullptr) nlopt_destroy(restore_opt_);
}

void SlsqpSolver::unscale(const double* y) noexcept {
  for (int i = 0; i < nu_; ++i) {
    unscaled_[static_cast<std::size_t>(i)] = y[i] / scale_[static_cast<std::size_t>(i)];
  }
}

double SlsqpSolver::cost_cb(unsigned, const double* y, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolver*>(data);
  ++self->evals_;
  if (self->deadline_ns_ != 0 && cap_clock_ns() > self->deadline_ns_) {
    self->capped_ = true;
    nlopt_force_stop(self->opt_);
  }
  self->unscale(y);
  const double* x = self->unscaled_.data();
  const double f = self->problem_.cost(x, grad);
  if (grad != nullptr) {
    for (int i = 0; i < self->nu_; ++i) grad[i] /= self->scale_[static_cast<std::size_t>(i)];
  }
  self->record_if_feasible(x, f);
  return f;
}

void SlsqpSolver::record_if_feasible(const double* x, double f) noexcept {
  // SLSQP approaches active constraints from either side: accept iterates within half the inner
  // margin (the independent check against TH decides in the end).
  if (problem_.max_violation(x) > 0.5 * params_.inner_margin) return;
  if (!have_best_ || f < best_cost_) {
    std::copy(x, x + nu_, best_x_.begin());
    best_cost_ = f;
    have_best_ = true;
  }
}

double SlsqpSolver::zero_cb(unsigned n, const double*, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolver*>(data);
  ++self->evals_;
  if (grad != nullptr) std::fill(grad, grad + n, 0.0);
  if (!self->have_best_ && self->deadline_ns_ != 0 && cap_clock_ns() > self->deadline_ns_) {
    self->capped_ = true;
  }
  if (self->have_best_ || self->capped_) nlopt_force_stop(self->restore_opt_);
  return 0.0;
}

void SlsqpSolver::cons_cb(unsigned, double* result, unsigned, const double* y, double* grad,
                          void* data) {
  auto* self = static_cast<SlsqpSolver*>(data);
  self->unscale(y);
  const double* x = self->unscaled_.data();
  self->problem_.constraints(x, result, grad);
  if (grad != nullptr) {
    const int nu = self->nu_;
    const int m = self->problem_.constraints_size();
    for (int c = 0; c < m; ++c) {
      double* row = grad + static_cast<std::size_t>(c) * static_cast<std::size_t>(nu);
      for (int i = 0; i < nu; ++i) row[i] /= self->scale_[static_cast<std::size_t>(i)];
    }
  }
  if (self->restoring_) self->record_if_feasible(x, 0.0);
}

int SlsqpSolver::run(nlopt_opt_s* opt, bool restoration, double* x, int max_eval) noexcept {
  restoring_ = restoration;
  const int m = problem_.constraints_size();
  nlopt_remove_inequality_constraints(opt);
  if (m > 0) {
    nlopt_add_inequality_mconstraint(opt, static_cast<unsigned>(m), &SlsqpSolver::cons_cb, this,
                                     tol_.data());
  }
  // SLSQP sees y = scale_ * u (scale_ > 0): bounds, start and result are mapped.
  const auto lb = problem_.lower();
  const auto ub = problem_.upper();
  for (int i = 0; i < nu_; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    slb_[ui] = lb[ui] * scale_[ui];
    sub_[ui] = ub[ui] * scale_[ui];
    x[i] *= scale_[ui];
  }
  nlopt_set_lower_bounds(opt, slb_.data());
  nlopt_set_upper_bounds(opt, sub_.data());
  nlopt_set_min_objective(opt, restoration ? &SlsqpSolver::zero_cb : &SlsqpSolver::cost_cb, this);
  nlopt_set_maxeval(opt, std::max(1, max_eval));
  nlopt_set_maxtime(opt, 0.0);  // the cap is ours (thread CPU time, checked per evaluation)
  nlopt_set_ftol_rel(opt, restoration ? 0.0 : params_.ftol_rel);
  nlopt_set_xtol_rel(opt, restoration ? 0.0 : 1e-8);
  double f = 0.0;
  const nlopt_result r = nlopt_optimize(opt, x, &f);
  for (int i = 0; i < nu_; ++i) x[i] /= scale_[static_cast<std::size_t>(i)];
  restoring_ = false;
  return static_cast<int>(r);
}

bool SlsqpSolver::restore(NmpcStepStats& stats) noexcept {
  const auto guess = problem_.guess();
  std::copy(guess.begin(), guess.end(), x_.begin());
  have_best_ = false;
  best_cost_ = kInf;
  evals_ = 0;
  if (problem_.constraints_size() == 0) return true;
  capped_ = false;
  run(restore_opt_, true, x_.data(), params_.restore_iterations);
  stats.time_capped = stats.time_capped || capped_;
  stats.restore_evaluations = evals_;
  stats.restored = true;
  if (!have_best_) return false;
  std::copy(best_x_.begin(), best_x_.end(), guess.begin());
  return true;
}

bool SlsqpSolver::solve(double* u, NmpcStepStats& stats) noexcept {
  const std::int64_t t0 = realtime::monotonic_ns();
  deadline_ns_ = params_.time_budget_ms > 0
                     ? cap_clock_ns() + static_cast<std::int64_t>(params_.time_budget_ms * 1e6)
                     : 0;
  // A repeated solve in the same plan() step (after a re-screen) gets what is left of the step's
  // budget, so one step stays within time_budget_ms (plus the check).
  if (deadline_ns_ != 0 && step_deadline_ns_ != 0) {
    deadline_ns_ = std::min(deadline_ns_, step_deadline_ns_);
  }
  const auto guess = problem_.guess();
  stats.restored = false;
  stats.restore_evaluations = 0;
  stats.evaluations = 0;
  const double viol = problem_.max_violation(guess.data());
  stats.guess_feasible = viol <= 0.5 * params_.inner_margin;
  if (!stats.guess_feasible && params_.restoration) restore(stats);
  // Main solve from the (restored) guess; the best feasible iterate wins.
  std::copy(guess.begin(), guess.end(), x_.begin());
  have_best_ = false;
  best_cost_ = kInf;
  if (problem_.max_violation(guess.data()) <= 0.5 * params_.inner_margin) {
    std::copy(guess.begin(), guess.end(), best_x_.begin());
    best_cost_ = problem_.cost(guess.data(), nullptr);
    have_best_ = true;
  }
  evals_ = 0;
  capped_ = false;
  stats.nlopt_result = run(opt_, false, x_.data(), params_.max_iterations);
  stats.time_capped = stats.time_capped || capped_;
  stats.evaluations = evals_;
  deadline_ns_ = 0;
  stats.solve_ms = 1e-6 * static_cast<double>(realtime::monotonic_ns() - t0);
  if (!have_best_) return false;
  std::copy(best_x_.begin(), best_x_.end(), u);
  stats.cost = best_cost_;
  return true;
}

}  // namespace sai::rt::nmpc
