#include "host/skill/cpd_m_step.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>

namespace sai::host::skill {
namespace {

// tr(X^T d(Pt1) X)
double weighted_xx(const Eigen::MatrixXd& x, const EStepSums& e) {
  return (e.pt1.asDiagonal() * x).cwiseProduct(x).sum();
}

// The weighted means and cross terms both linear M-steps start from.
struct Moments {
  Eigen::VectorXd mu_x, mu_y;
  Eigen::MatrixXd a;   // D x D: PX^T Y - Np mu_x mu_y^T
  Eigen::MatrixXd yy;  // D x D: Yc^T d(P1) Yc
  double xx = 0.0;     // tr(X^T d(Pt1) X) - Np |mu_x|^2
};

Moments moments(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e) {
  const double xpx = weighted_xx(x, e);
  Moments m;
  m.mu_x = x.transpose() * e.pt1 / e.np;
  m.mu_y = y.transpose() * e.p1 / e.np;
  m.a = e.px.transpose() * y - e.np * m.mu_x * m.mu_y.transpose();
  const Eigen::MatrixXd yc = y.rowwise() - m.mu_y.transpose();
  m.yy = yc.transpose() * e.p1.asDiagonal() * yc;
  m.xx = xpx - e.np * m.mu_x.squaredNorm();
  return m;
}

}  // namespace

Eigen::MatrixXd apply_linear(const LinearParams& p, const Eigen::MatrixXd& points) {
  return (points * p.linear.transpose()).rowwise() + p.translation.transpose();
}

void rigid_m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
                  bool with_scale, LinearParams& p, double& sigma2, Eigen::MatrixXd& transformed) {
  const int d = static_cast<int>(x.cols());
  const Moments m = moments(x, y, e);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(m.a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::MatrixXd c = Eigen::MatrixXd::Identity(d, d);
  c(d - 1, d - 1) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  p.rotation = svd.matrixU() * c * svd.matrixV().transpose();
  const double tr_ar = (m.a.transpose() * p.rotation).trace();
  const double tr_yy = m.yy.trace();
  p.scale = (with_scale && tr_yy > 1e-300) ? tr_ar / tr_yy : 1.0;
  p.linear = p.scale * p.rotation;
  sigma2 = with_scale ? (m.xx - p.scale * tr_ar) / (e.np * d)
                      : (m.xx - 2.0 * tr_ar + tr_yy) / (e.np * d);
  p.translation = m.mu_x - p.linear * m.mu_y;
  transformed = apply_linear(p, y);
}

bool affine_m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
                   LinearParams& p, double& sigma2, Eigen::MatrixXd& transformed, int* rank) {
  const int d = static_cast<int>(x.cols());
  const Moments m = moments(x, y, e);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(m.yy);
  if (lu.rank() < d) {
    *rank = static_cast<int>(lu.rank());
    return false;
  }
  p.linear = m.a * lu.inverse();
  sigma2 = (m.xx - (m.a * p.linear.transpose()).trace()) / (e.np * d);
  p.translation = m.mu_x - p.linear * m.mu_y;
  transformed = apply_linear(p, y);
  return true;
}

void nonrigid_m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
                     double lambda, const GaussKernelMatrix& kernel, Eigen::MatrixXd& coefficients,
                     double& sigma2, Eigen::MatrixXd& transformed) {
  const int d = static_cast<int>(x.cols());
  const double xpx = weighted_xx(x, e);
  const Eigen::VectorXd p1 = e.p1.cwiseMax(1e-12);
  const Eigen::VectorXd dg = (lambda * sigma2) * p1.cwiseInverse();
  const Eigen::MatrixXd rhs = p1.cwiseInverse().asDiagonal() * e.px - y;
  coefficients = kernel.solve(dg, rhs);
  transformed = y + kernel.multiply(coefficients);
  const double t1 = (e.px.cwiseProduct(transformed)).sum();
  const double t2 = (e.p1.asDiagonal() * transformed).cwiseProduct(transformed).sum();
  sigma2 = (xpx - 2.0 * t1 + t2) / (e.np * d);
}

}  // namespace sai::host::skill
