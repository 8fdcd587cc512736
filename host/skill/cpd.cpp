#include "host/skill/cpd.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "shared/realtime/clock.hpp"

namespace sai::host::skill {
namespace {

// Sums the E-step needs, from one pass over the target points (no N x M storage).
struct EStep {
  Eigen::VectorXd p1;   // M
  Eigen::VectorXd pt1;  // N
  Eigen::MatrixXd px;   // M x D
  double np = 0.0;
  double neg_log_likelihood = 0.0;
};

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void e_step(const Eigen::MatrixXd& x, const RowMajorMatrix& ty_t /* D x M, rows contiguous */, double sigma2,
            double w, EStep& out, Eigen::ArrayXd& work) {
  const int n = static_cast<int>(x.rows());
  const int m = static_cast<int>(ty_t.cols());
  const int d = static_cast<int>(x.cols());
  out.p1.setZero(m);
  out.pt1.resize(n);
  out.px.setZero(m, d);
  const double c = w > 0.0 ? std::pow(2.0 * std::numbers::pi * sigma2, 0.5 * d) * w /
                                 (1.0 - w) * static_cast<double>(m) / static_cast<double>(n)
                           : 0.0;
  const double k = -0.5 / sigma2;
  double nll = 0.0;
  work.resize(m);
  for (int i = 0; i < n; ++i) {
    work = (ty_t.row(0).array() - x(i, 0)).square();
    for (int j = 1; j < d; ++j) work += (ty_t.row(j).array() - x(i, j)).square();
    // Clamp the exponent: exp() of very negative numbers gives subnormals, which are ~50x slower
    // and contribute nothing (e^-500 ~ 1e-217).
    work = (work * k).max(-500.0).exp();
    const double s = work.sum();
    const double den = s + c;
    if (!(den > 0.0)) {
      out.pt1(i) = 0.0;
      nll += 745.0;  // exp underflow: this point is far from every centroid
      continue;
    }
    nll -= std::log(den);
    work /= den;
    out.pt1(i) = s / den;
    out.p1 += work.matrix();
    for (int j = 0; j < d; ++j) out.px.col(j) += work.matrix() * x(i, j);
  }
  out.np = out.pt1.sum();
  out.neg_log_likelihood = nll + 0.5 * n * d * std::log(sigma2);
}

Eigen::MatrixXd gauss_kernel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double beta) {
  Eigen::MatrixXd g(a.rows(), b.rows());
  const double k = -0.5 / (beta * beta);
  for (int j = 0; j < b.rows(); ++j) {
    g.col(j) = ((a.rowwise() - b.row(j)).rowwise().squaredNorm() * k).array().exp().matrix();
  }
  return g;
}

double initial_sigma2(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  // sum_{m,n} |x_n - y_m|^2 / (D M N) from first and second moments, O((M + N) D).
  const double n = static_cast<double>(x.rows());
  const double m = static_cast<double>(y.rows());
  const Eigen::VectorXd sx = x.colwise().sum();
  const Eigen::VectorXd sy = y.colwise().sum();
  const double total = m * x.squaredNorm() + n * y.squaredNorm() - 2.0 * sx.dot(sy);
  return std::max(0.0, total / (static_cast<double>(x.cols()) * m * n));
}

}  // namespace

std::string_view to_string(CpdStop stop) {
  switch (stop) {
    case CpdStop::kConverged: return "converged";
    case CpdStop::kIterations: return "iteration cap";
    case CpdStop::kTimeBudget: return "time budget";
    case CpdStop::kDegenerate: return "degenerate (sigma^2 reached 0)";
  }
  return "unknown";
}

Eigen::MatrixXd CpdResult::apply(const Eigen::MatrixXd& points) const {
  if (transform == CpdTransform::kNonRigid) {
    if (coefficients.size() == 0) return points;
    return points + gauss_kernel(points, centres, beta) * coefficients;
  }
  return (points * linear.transpose()).rowwise() + translation.transpose();
}

Result<CpdResult> cpd_register(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                               CpdTransform transform, const CpdOptions& o) {
  const int n = static_cast<int>(x.rows());
  const int m = static_cast<int>(y.rows());
  const int d = static_cast<int>(x.cols());
  if (n < 1 || m < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CPD: both point sets need at least one point (target " + std::to_string(n) +
                          ", source " + std::to_string(m) + ")");
  }
  if (y.cols() != d || (d != 2 && d != 3)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CPD: point sets must both be 2-D or 3-D (target " + std::to_string(d) +
                          " columns, source " + std::to_string(y.cols()) + ")");
  }
  if (!x.allFinite() || !y.allFinite()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CPD: point sets contain NaN or Inf; drop those samples first");
  }
  if (!(o.w >= 0.0 && o.w < 1.0) || o.max_iterations < 1 || !(o.tolerance >= 0.0) ||
      !(o.beta > 0.0) || !(o.lambda > 0.0) || o.low_rank < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CPD: need 0 <= w < 1, max_iterations >= 1, tolerance >= 0, beta > 0, "
                      "lambda > 0, low_rank >= 1");
  }
  const std::int64_t start_ns = realtime::monotonic_ns();
  CpdResult r;
  r.transform = transform;
  r.beta = o.beta;
  r.linear = Eigen::MatrixXd::Identity(d, d);
  r.rotation = r.linear;
  r.translation = Eigen::VectorXd::Zero(d);
  r.transformed = y;
  r.centres = y;
  r.coefficients = Eigen::MatrixXd::Zero(m, d);
  double sigma2 = initial_sigma2(x, y);
  if (!(sigma2 > o.min_sigma2)) {
    // Identical points: only a translation can be recovered.
    r.translation = (x.colwise().mean() - y.colwise().mean()).transpose();
    if (transform == CpdTransform::kNonRigid) {
      r.coefficients.setZero();
      r.centres = y;
      r.transformed = y.rowwise() + r.translation.transpose();
      // Express the shift as a non-rigid field is not possible exactly; fall back to rigid form.
      r.transform = CpdTransform::kRigid;
    } else {
      r.transformed = y.rowwise() + r.translation.transpose();
    }
    r.stop = CpdStop::kDegenerate;
    return r;
  }

  // Non-rigid kernel: dense G or its low-rank factor F (G ~ F F^T).
  Eigen::MatrixXd g, f;
  if (transform == CpdTransform::kNonRigid) {
    if (o.kernel == GaussKernel::kDirect) {
      g = gauss_kernel(y, y, o.beta);
    } else {
      const int k = std::min(o.low_rank, m);
      Eigen::MatrixXd landmarks(k, d);
      for (int i = 0; i < k; ++i) {
        landmarks.row(i) = y.row(static_cast<int>((static_cast<long>(i) * m) / k));
      }
      const Eigen::MatrixXd c = gauss_kernel(y, landmarks, o.beta);
      const Eigen::MatrixXd wl = gauss_kernel(landmarks, landmarks, o.beta);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(wl);
      const double top = es.eigenvalues().maxCoeff();
      std::vector<int> keep;
      for (int i = 0; i < k; ++i) {
        if (es.eigenvalues()(i) > 1e-10 * top) keep.push_back(i);
      }
      f.resize(m, static_cast<int>(keep.size()));
      for (size_t j = 0; j < keep.size(); ++j) {
        f.col(static_cast<int>(j)) = c * es.eigenvectors().col(keep[j]) /
                                     std::sqrt(es.eigenvalues()(keep[j]));
      }
    }
  }

  EStep e;
  Eigen::ArrayXd work;
  RowMajorMatrix ty_t = y.transpose();
  double prev = std::numeric_limits<double>::infinity();
  r.stop = CpdStop::kIterations;
  for (int iter = 0; iter < o.max_iterations; ++iter) {
    e_step(x, ty_t, sigma2, o.w, e, work);
    r.objective = e.neg_log_likelihood;
    r.iterations = iter + 1;
    if (std::abs(prev - r.objective) <= o.tolerance * std::abs(r.objective)) {
      r.stop = CpdStop::kConverged;
      break;
    }
    prev = r.objective;
    if (!(e.np > 1e-12)) {
      r.stop = CpdStop::kDegenerate;
      break;
    }
    const double xpx = (e.pt1.asDiagonal() * x).cwiseProduct(x).sum();  // tr(X^T d(Pt1) X)
    if (transform == CpdTransform::kNonRigid) {
      const Eigen::VectorXd p1 = e.p1.cwiseMax(1e-12);
      const Eigen::VectorXd dg = (o.lambda * sigma2) * p1.cwiseInverse();
      const Eigen::MatrixXd rhs = p1.cwiseInverse().asDiagonal() * e.px - y;
      Eigen::MatrixXd w_coef;
      Eigen::MatrixXd gw;
      if (o.kernel == GaussKernel::kDirect) {
        Eigen::MatrixXd a = g;
        a.diagonal() += dg;
        w_coef = a.llt().solve(rhs);
        gw = g * w_coef;
      } else {
        const Eigen::VectorXd dinv = dg.cwiseInverse();
        const Eigen::MatrixXd dr = dinv.asDiagonal() * rhs;
        const Eigen::MatrixXd df = dinv.asDiagonal() * f;
        Eigen::MatrixXd inner = f.transpose() * df;
        inner.diagonal().array() += 1.0;
        w_coef = dr - df * inner.llt().solve(f.transpose() * dr);
        gw = f * (f.transpose() * w_coef);
      }
      r.coefficients = w_coef;
      r.transformed = y + gw;
      const double t1 = (e.px.cwiseProduct(r.transformed)).sum();
      const double t2 = (e.p1.asDiagonal() * r.transformed).cwiseProduct(r.transformed).sum();
      sigma2 = (xpx - 2.0 * t1 + t2) / (e.np * d);
    } else {
      const Eigen::VectorXd mu_x = x.transpose() * e.pt1 / e.np;
      const Eigen::VectorXd mu_y = y.transpose() * e.p1 / e.np;
      const Eigen::MatrixXd a = e.px.transpose() * y - e.np * mu_x * mu_y.transpose();  // D x D
      const Eigen::MatrixXd yc = y.rowwise() - mu_y.transpose();
      const Eigen::MatrixXd yy = yc.transpose() * e.p1.asDiagonal() * yc;  // D x D
      const double xx = xpx - e.np * mu_x.squaredNorm();
      if (transform == CpdTransform::kRigid) {
        Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
        Eigen::MatrixXd c = Eigen::MatrixXd::Identity(d, d);
        c(d - 1, d - 1) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
        r.rotation = svd.matrixU() * c * svd.matrixV().transpose();
        const double tr_ar = (a.transpose() * r.rotation).trace();
        const double tr_yy = yy.trace();
        r.scale = (o.scale && tr_yy > 1e-300) ? tr_ar / tr_yy : 1.0;
        r.linear = r.scale * r.rotation;
        sigma2 = o.scale ? (xx - r.scale * tr_ar) / (e.np * d)
                         : (xx - 2.0 * tr_ar + tr_yy) / (e.np * d);
      } else {
        Eigen::FullPivLU<Eigen::MatrixXd> lu(yy);
        if (lu.rank() < d) {
          return make_error(ErrorCode::kInvalidArgument,
                            "CPD affine: the source points are collinear/coplanar (rank " +
                                std::to_string(lu.rank()) + " < " + std::to_string(d) +
                                "); use the rigid transformation instead");
        }
        r.linear = a * lu.inverse();
        sigma2 = (xx - (a * r.linear.transpose()).trace()) / (e.np * d);
      }
      r.translation = mu_x - r.linear * mu_y;
      r.transformed = (y * r.linear.transpose()).rowwise() + r.translation.transpose();
    }
    ty_t = r.transformed.transpose();
    if (!(sigma2 > o.min_sigma2) || !std::isfinite(sigma2)) {
      sigma2 = o.min_sigma2;
      r.stop = CpdStop::kConverged;  // exact fit (noise-free)
      break;
    }
    if (o.time_budget_s > 0.0 &&
        static_cast<double>(realtime::monotonic_ns() - start_ns) * 1e-9 > o.time_budget_s) {
      r.stop = CpdStop::kTimeBudget;
      break;
    }
  }
  r.sigma2 = sigma2;
  if (!r.transformed.allFinite()) {
    return make_error(ErrorCode::kInternal,
                      "CPD: the registration diverged (non-finite result); check the inputs' scale");
  }
  return r;
}

}  // namespace sai::host::skill
