#include "host/skill/cpd_schedule.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sai::host::skill {
namespace {

Eigen::MatrixXd every_kth(const Eigen::MatrixXd& p, int k) {
  const int rows = (static_cast<int>(p.rows()) + k - 1) / k;
  Eigen::MatrixXd out(rows, p.cols());
  for (int i = 0; i < rows; ++i) out.row(i) = p.row(i * k);
  return out;
}

}  // namespace

double mean_spacing(const Eigen::MatrixXd& p) {
  const int n = static_cast<int>(p.rows());
  if (n < 2) return 0.0;
  std::vector<int> idx(n);
  for (int i = 0; i < n; ++i) idx[i] = i;
  std::sort(idx.begin(), idx.end(), [&](int a, int b) { return p(a, 0) < p(b, 0); });
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (int step : {-1, 1}) {
      for (int j = i + step; j >= 0 && j < n; j += step) {
        const double dx = p(idx[j], 0) - p(idx[i], 0);
        if (dx * dx >= best) break;
        best = std::min(best, (p.row(idx[j]) - p.row(idx[i])).squaredNorm());
      }
    }
    sum += std::sqrt(best);
  }
  return sum / n;
}

CoarseToFine::CoarseToFine(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, int coarse_levels,
                           double coarse_switch, double sigma2)
    : full_x_(x), full_y_(y) {
  const long smallest = std::min(x.rows(), y.rows());
  if (coarse_levels < 1 || smallest / 2 < kCoarseMinPoints) {
    levels_.emplace_back();
    return;
  }
  const double h = std::max(mean_spacing(x), mean_spacing(y));
  for (int l = coarse_levels; l >= 1; --l) {
    const int f = 1 << l;
    if (smallest / f < kCoarseMinPoints) continue;
    Level lv;
    lv.factor = f;
    lv.refine_sigma2 = std::pow(coarse_switch * f * h, 2);
    if (!(h > 0.0) || !(sigma2 > lv.refine_sigma2)) continue;
    lv.x = every_kth(x, f);
    lv.y = every_kth(y, f);
    levels_.push_back(std::move(lv));
  }
  levels_.emplace_back();
}

double CoarseToFine::tolerance(double full_tolerance) const {
  return coarse() ? std::max(full_tolerance, kCoarseTolerance) : full_tolerance;
}

}  // namespace sai::host::skill
