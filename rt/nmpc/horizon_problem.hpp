// HorizonProblem: the optimisation problem of one NMPC-MP step over U = [u_0 .. u_{ch-1}]
// (single shooting, rt/nmpc/shooting.hpp): the goal, the input bounds and the initial guess
// (set by NmpcPlanner), and the evaluation of
//   cost eq. 4.51 with its analytic gradient eq. 4.56 (ee_jacobian / quaternion_jacobian, the
//     S_U structure as suffix sums);
//   constraints g(U) <= 0 of the ConstraintScreen's selection: threshold - sd per collision group
//     (gradient eq. 4.60 through position_jacobian at the witness point; for a self-collision
//     pair minus the other body's at its witness point), joint-position limits and delta-u
//     bounds (linear).
// One evaluation (FK, Jacobians, FCL queries of every horizon step) is shared by cost and
// constraints at the same U (cached) and split over the WorkerPool's threads by horizon step.
// Allocation: only in the constructor and reserve().
#pragma once

#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "rt/nmpc/constraint_screen.hpp"
#include "rt/nmpc/horizon_obstacles.hpp"
#include "rt/nmpc/nmpc_params.hpp"
#include "rt/nmpc/worker_pool.hpp"

namespace sai::rt::nmpc {

class HorizonProblem {
 public:
  HorizonProblem(const robot::ArmModel& arm, const NmpcParams& params,
                 std::span<const CapsuleGeom> capsules, const HorizonObstacles& obstacles,
                 const ConstraintScreen& screen);
  void reserve(int max_obstacles, std::size_t self_pairs);  // allocates

  int variables() const noexcept { return nu_; }
  int constraints_size() const noexcept { return screen_.size(); }
  int threads() const noexcept { return pool_.threads(); }

  // Start state, goal and TH_eff of this step; invalidates the evaluation cache.
  void set(const hal::JointArray& q0, const Eigen::Vector3d& p_goal,
           const Eigen::Quaterniond& xi_goal, double th_eff) noexcept;
  const hal::JointArray& q0() const noexcept { return q0_; }
  const Eigen::Vector3d& goal_position() const noexcept { return p_goal_; }
  const Eigen::Quaterniond& goal_orientation() const noexcept { return xi_goal_; }
  double th_eff() const noexcept { return th_eff_; }

  // Box bounds and initial guess (size variables()), written by the planner.
  std::span<double> lower() noexcept { return lb_; }
  std::span<double> upper() noexcept { return ub_; }
  std::span<double> guess() noexcept { return guess_; }
  std::span<const double> lower() const noexcept { return lb_; }
  std::span<const double> upper() const noexcept { return ub_; }
  std::span<const double> guess() const noexcept { return guess_; }

  // Cost (eq. 4.51) at U and, if grad is not null, its gradient (eq. 4.56).
  double cost(const double* u, double* grad) noexcept;
  // Constraint values g (size constraints_size()) and, if grad is not null, their gradients
  // (row-major, constraints_size() x variables()).
  void constraints(const double* u, double* g, double* grad) noexcept;
  // max_c g_c(U) (<= 0: feasible); -1 without constraints.
  double max_violation(const double* u) noexcept;
  // Called whenever the screen's selection changed.
  void invalidate() noexcept { cache_valid_ = false; }
  // Global guidance (guidance.hpp): adds w * sum_{i=1..ph} |q_i - q_ref|^2 to the cost (and its
  // gradient), pulling the horizon toward a waypoint configuration; null: no such term.
  void set_joint_target(const hal::JointArray* q_ref, double w) noexcept {
    q_ref_ = q_ref;
    q_ref_weight_ = w;
    cache_valid_ = false;
  }

 private:
  struct WorkerScratch {
    kinematics::ChainState fk;
    kinematics::Jacobian6 j6;
    kinematics::JacobianQuat jq;
    kinematics::Jacobian3 j3;
  };
  static void eval_body(void* ctx, int worker, int begin, int end);
  void eval_steps(int worker, int begin, int end) noexcept;
  void evaluate(const double* u) noexcept;  // fills the cache for u

  const robot::ArmModel& arm_;
  const NmpcParams& params_;
  std::span<const CapsuleGeom> capsules_;
  const HorizonObstacles& obstacles_;
  const ConstraintScreen& screen_;
  int n_;
  int nu_;

  hal::JointArray q0_{};
  Eigen::Vector3d p_goal_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond xi_goal_ = Eigen::Quaterniond::Identity();
  Eigen::Matrix<double, 3, 4> pi_d_ = Eigen::Matrix<double, 3, 4>::Zero();
  double th_eff_ = 0.0;
  const hal::JointArray* q_ref_ = nullptr;
  double q_ref_weight_ = 0.0;
  std::vector<double> lb_, ub_, guess_;

  // Evaluation cache.
  std::vector<double> cache_u_;
  bool cache_valid_ = false;
  std::vector<hal::JointArray> q_traj_;  // q_0..q_ph
  std::vector<double> step_cost_;        // [ph + 1]
  std::vector<double> step_grad_;        // [(ph + 1) * n]
  std::vector<double> group_value_;      // [groups]
  std::vector<double> group_grad_;       // [groups * n] (w.r.t. q_step)
  double cache_cost_ = 0.0;
  std::vector<double> cache_grad_;  // [nu]
  std::vector<double> acc_;         // [n] suffix sum
  std::vector<double> cons_tmp_;    // [screen max size]
  std::vector<WorkerScratch> scratch_;
  WorkerPool pool_;
};

}  // namespace sai::rt::nmpc
