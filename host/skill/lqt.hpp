// Finite-horizon discrete linear quadratic tracking on a double integrator (dissertation
// eq. 2.45-2.49; DESIGN.md §5).
//
// Promises:
//  * State xi = [x; xdot] (2d), A = [I dt I; 0 I], B = [dt^2/2 I; dt I] (eq. 2.46); cost
//    sum (xi_t - mu_t)^T Q_t (xi_t - mu_t) + u_t^T R u_t with Q_t = Sigma_t^{-1}, R = r I.
//  * The backward pass is eq. 2.48 for P_t; the affine term is carried as p_t (V_t(xi) =
//    xi^T P_t xi - 2 xi^T p_t), an equivalent form of eq. 2.49's d_t. The forward pass starts from
//    the given current state, so a reproduction always starts where the robot is.
//  * skill_reference() turns an HSMM into its step-wise state sequence (state i for round(mu_i^D)
//    samples), in the skill's learned frame (origin + relative means).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "host/skill/hsmm.hpp"
#include "shared/error.hpp"

namespace sai::host::skill {

struct LqtReference {
  Eigen::MatrixXd means;                    // T x 2d: [x, xdot] per step
  std::vector<Eigen::MatrixXd> precisions;  // T of 2d x 2d (Q_t)
};

// Reference from `start_fraction` (0 = start of the skill, 1 = end) to the end of the skill.
Result<LqtReference> skill_reference(const HsmmModel& model, double start_fraction = 0.0);

// Tracks `reference` from state `x0` (2d). Returns the state trajectory (T x 2d), row 0 = x0.
Result<Eigen::MatrixXd> lqt_track(const LqtReference& reference, const Eigen::VectorXd& x0,
                                  double dt, double control_weight);

// Convenience: positions (T x d) of the skill reproduced from `x0` = [position, velocity].
Result<Trajectory> reproduce_skill(const HsmmModel& model, const Eigen::VectorXd& x0,
                                   double start_fraction, double control_weight);

}  // namespace sai::host::skill
