// The Gauss transform of CPD's E-step (Myronenko & Song 2010, eq. 5.3-5.5; internal to cpd.cpp):
// for targets X (N x D) and centroids T(Y) (M x D), D = 2 or 3, the posterior sums
//   P1 = P 1, Pt1 = P^T 1, PX = P X, Np = 1^T P 1 and the negative log-likelihood,
// with P(m | x_n) = e_mn / (sum_k e_kn + c), e_mn = exp(-|x_n - T(y_m)|^2 / (2 sigma^2)) and the
// outlier term c = (2 pi sigma^2)^(D/2) w / (1 - w) M / N.
//
// Promises:
//  * One pass over the targets: memory O(M D), never the N x M matrix P.
//  * Each row is scaled by its largest term (log-sum-exp), so a far point never gives 0 / 0.
//  * DirectGaussTransform evaluates every term. TruncatedGaussTransform skips, per target, the
//    centroids with |x_n - T(y_m)|^2 > u_n + 2 sigma^2 ln(M / truncation), u_n >= the nearest
//    centroid's squared distance: each skipped term is below truncation / M of its row's largest,
//    so a row's skipped mass is at most `truncation` times its kept mass (relative error <=
//    truncation in P1, Pt1, PX and the objective). When the window covers every centroid it is
//    the direct transform, term for term.
//  * Exponentials are vectorised (relative error < 1e-14; AVX2 picked at run time on x86-64,
//    without FMA, so every CPU gets the same results).
//  * An object keeps buffers (and the sort orders) between calls: one per registration level;
//    reset() when the point sets change.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

namespace sai::host::skill {

struct EStepSums {
  Eigen::VectorXd p1;   // M
  Eigen::VectorXd pt1;  // N
  Eigen::MatrixXd px;   // M x D
  double np = 0.0;
  double neg_log_likelihood = 0.0;
};

class GaussTransform {
 public:
  virtual ~GaussTransform() = default;
  virtual void e_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& ty, double sigma2, double w,
                      EStepSums& out) = 0;
  // Forget what was kept from the previous point sets.
  virtual void reset() = 0;
};

// `truncation` in [0, 1): 0 gives the direct transform.
std::unique_ptr<GaussTransform> make_gauss_transform(double truncation);

class DirectGaussTransform;
class TruncatedGaussTransform;

}  // namespace sai::host::skill
