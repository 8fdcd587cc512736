// CPD's M-steps (Myronenko & Song 2010, Fig. 2-4; internal to cpd.cpp): from the E-step sums,
// the transformation's parameters, the new sigma^2 and T(Y).
#pragma once

#include <Eigen/Core>

#include "host/skill/gauss_kernel.hpp"
#include "host/skill/gauss_transform.hpp"

namespace sai::host::skill {

// A linear transformation T(y) = A y + t while EM runs. Rigid: A = s R after every M-step (an
// extrapolated SQUAREM point moves only A, t and sigma^2).
struct LinearParams {
  Eigen::MatrixXd linear;    // A
  Eigen::MatrixXd rotation;  // rigid: R
  double scale = 1.0;        // rigid: s
  Eigen::VectorXd translation;
};

// T(points) = points A^T + t.
Eigen::MatrixXd apply_linear(const LinearParams& p, const Eigen::MatrixXd& points);

// Similarity (with_scale) or rotation + translation; updates p, sigma2, transformed.
void rigid_m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
                  bool with_scale, LinearParams& p, double& sigma2, Eigen::MatrixXd& transformed);

// false: the weighted source is rank-deficient (rank in *rank; p, sigma2, transformed unchanged).
bool affine_m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
                   LinearParams& p, double& sigma2, Eigen::MatrixXd& transformed, int* rank);

// (G + lambda sigma^2 d(P1)^-1) W = d(P1)^-1 PX - Y; T(Y) = Y + G W. sigma2 in: the current one.
void nonrigid_m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
                     double lambda, const GaussKernelMatrix& kernel, Eigen::MatrixXd& coefficients,
                     double& sigma2, Eigen::MatrixXd& transformed);

}  // namespace sai::host::skill
