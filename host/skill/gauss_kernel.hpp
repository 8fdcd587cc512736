// The Gaussian kernel G of CPD's non-rigid transformation (Myronenko & Song 2010 §5; internal to
// cpd.cpp): G_ij = exp(-|y_i - y_j|^2 / (2 beta^2)) over the M source points, and the two
// operations the non-rigid M-step needs from it.
//
// Promises:
//  * DenseGaussKernel keeps G (M x M) and solves (G + diag(d)) W = R by Cholesky: O(M^3) per solve.
//  * LowRankGaussKernel keeps a Nystroem factor F (M x k, k <= `rank` landmarks spread evenly over
//    the source order; eigenvalues below 1e-10 of the largest dropped) with G ~ F F^T, and solves
//    by the Woodbury identity: O(M k^2). With rank >= M it is G up to the dropped eigenvalues.
//  * multiply(W) = G W (or F F^T W).
#pragma once

#include <memory>

#include <Eigen/Core>

#include "host/skill/cpd.hpp"

namespace sai::host::skill {

// exp(-|a_i - b_j|^2 / (2 beta^2)), rows of a by rows of b.
Eigen::MatrixXd gauss_kernel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double beta);

class GaussKernelMatrix {
 public:
  virtual ~GaussKernelMatrix() = default;
  // W with (G + diag(d)) W = rhs (d > 0, M; rhs M x D).
  virtual Eigen::MatrixXd solve(const Eigen::VectorXd& d, const Eigen::MatrixXd& rhs) const = 0;
  virtual Eigen::MatrixXd multiply(const Eigen::MatrixXd& w) const = 0;
};

class DenseGaussKernel final : public GaussKernelMatrix {
 public:
  DenseGaussKernel(const Eigen::MatrixXd& y, double beta);
  Eigen::MatrixXd solve(const Eigen::VectorXd& d, const Eigen::MatrixXd& rhs) const override;
  Eigen::MatrixXd multiply(const Eigen::MatrixXd& w) const override;

 private:
  Eigen::MatrixXd g_;
};

class LowRankGaussKernel final : public GaussKernelMatrix {
 public:
  LowRankGaussKernel(const Eigen::MatrixXd& y, double beta, int rank);
  Eigen::MatrixXd solve(const Eigen::VectorXd& d, const Eigen::MatrixXd& rhs) const override;
  Eigen::MatrixXd multiply(const Eigen::MatrixXd& w) const override;

 private:
  Eigen::MatrixXd f_;
};

std::unique_ptr<GaussKernelMatrix> make_gauss_kernel(const Eigen::MatrixXd& y,
                                                     const CpdOptions& options);

}  // namespace sai::host::skill
