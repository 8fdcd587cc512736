#include "host/skill/gauss_kernel.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace sai::host::skill {

Eigen::MatrixXd gauss_kernel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double beta) {
  Eigen::MatrixXd g(a.rows(), b.rows());
  const double k = -0.5 / (beta * beta);
  for (int j = 0; j < b.rows(); ++j) {
    g.col(j) = ((a.rowwise() - b.row(j)).rowwise().squaredNorm() * k).array().exp().matrix();
  }
  return g;
}

DenseGaussKernel::DenseGaussKernel(const Eigen::MatrixXd& y, double beta)
    : g_(gauss_kernel(y, y, beta)) {}

Eigen::MatrixXd DenseGaussKernel::solve(const Eigen::VectorXd& d,
                                        const Eigen::MatrixXd& rhs) const {
  Eigen::MatrixXd a = g_;
  a.diagonal() += d;
  return a.llt().solve(rhs);
}

Eigen::MatrixXd DenseGaussKernel::multiply(const Eigen::MatrixXd& w) const { return g_ * w; }

LowRankGaussKernel::LowRankGaussKernel(const Eigen::MatrixXd& y, double beta, int rank) {
  const int m = static_cast<int>(y.rows());
  const int d = static_cast<int>(y.cols());
  const int k = std::min(rank, m);
  Eigen::MatrixXd landmarks(k, d);
  for (int i = 0; i < k; ++i) {
    landmarks.row(i) = y.row(static_cast<int>((static_cast<long>(i) * m) / k));
  }
  const Eigen::MatrixXd c = gauss_kernel(y, landmarks, beta);
  const Eigen::MatrixXd wl = gauss_kernel(landmarks, landmarks, beta);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(wl);
  const double top = es.eigenvalues().maxCoeff();
  std::vector<int> keep;
  for (int i = 0; i < k; ++i) {
    if (es.eigenvalues()(i) > 1e-10 * top) keep.push_back(i);
  }
  f_.resize(m, static_cast<int>(keep.size()));
  for (size_t j = 0; j < keep.size(); ++j) {
    f_.col(static_cast<int>(j)) =
        c * es.eigenvectors().col(keep[j]) / std::sqrt(es.eigenvalues()(keep[j]));
  }
}

Eigen::MatrixXd LowRankGaussKernel::solve(const Eigen::VectorXd& d,
                                          const Eigen::MatrixXd& rhs) const {
  // Woodbury: (F F^T + D)^-1 = D^-1 - D^-1 F (I + F^T D^-1 F)^-1 F^T D^-1, O(M k^2).
  // I + F^T D^-1 F as a symmetric rank update (lower triangle, all LLT reads): half a GEMM.
  const Eigen::VectorXd dinv = d.cwiseInverse();
  const Eigen::MatrixXd dr = dinv.asDiagonal() * rhs;
  const Eigen::MatrixXd sf = dinv.cwiseSqrt().asDiagonal() * f_;
  Eigen::MatrixXd inner = Eigen::MatrixXd::Identity(f_.cols(), f_.cols());
  inner.selfadjointView<Eigen::Lower>().rankUpdate(sf.transpose());
  return dr - dinv.asDiagonal() * (f_ * inner.llt().solve(f_.transpose() * dr));
}

Eigen::MatrixXd LowRankGaussKernel::multiply(const Eigen::MatrixXd& w) const {
  return f_ * (f_.transpose() * w);
}

std::unique_ptr<GaussKernelMatrix> make_gauss_kernel(const Eigen::MatrixXd& y,
                                                     const CpdOptions& o) {
  if (o.kernel == GaussKernel::kDirect) return std::make_unique<DenseGaussKernel>(y, o.beta);
  return std::make_unique<LowRankGaussKernel>(y, o.beta, o.low_rank);
}

}  // namespace sai::host::skill
