#include "host/skill/cpd.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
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

// Buffers reused across the iterations of one registration: O(M D) memory.
struct EStepWorkspace {
  std::vector<int> order;   // centroid index by position along the sort axis
  int order_axis = -1;      // the axis `order` is sorted along (-1: identity)
  std::vector<int> xorder;  // target index by position along the sort axis
  int xaxis = -1;           // the axis xorder is sorted along (-1: none; the targets are fixed)
  RowMajorMatrix ys;        // D x M, the centroids in `order`
  RowMajorMatrix acc;       // (1 + D) x M, in `order`: row 0 = P1, rows 1.. = (P X)^T
  Eigen::ArrayXd work;      // M + 4 (the kernels pad to a multiple of 4)
};

// The per-row kernels of the E-step, four doubles at a time with GCC vector extensions (SSE2
// pairs on baseline x86-64, NEON elsewhere). On x86-64 they are also compiled for AVX2 and picked
// at run time (target_clones), so the build stays baseline x86-64; neither clone has FMA, so
// every CPU gets the same results. Not in sanitizer builds: the clones' ifunc resolver runs
// during relocation, before the sanitizer runtime is up, and crashes when instrumented.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
#define SAI_CPD_KERNEL [[gnu::target_clones("avx2", "default")]]
#else
#define SAI_CPD_KERNEL
#endif

// Internal functions only, so the 32-byte vector ABI note (-Wpsabi, reported at the end of the
// file) does not matter.
#pragma GCC diagnostic ignored "-Wpsabi"
using V4d = double __attribute__((vector_size(32)));
using V4i = std::int64_t __attribute__((vector_size(32)));

inline V4d load4(const double* p) {
  V4d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store4(double* p, V4d v) { std::memcpy(p, &v, sizeof v); }

// 2^(j/32), j = 0..31, as bit patterns (correctly rounded by exp2; 2^k is added to the exponent).
// Filled at static initialisation; only read by cpd_register's E-steps.
struct Exp2Table {
  std::int64_t bits[32];
  Exp2Table() {
    for (int j = 0; j < 32; ++j) bits[j] = std::bit_cast<std::int64_t>(std::exp2(j / 32.0));
  }
};
const Exp2Table kExp2Table;

// e^x for x <= 0: x = (32 k + j) ln2 / 32 + r with |r| <= ln2 / 64, e^x = 2^k 2^(j/32) e^r,
// 2^(j/32) from a 32-entry table and e^r by its degree-5 Taylor polynomial (remainder <= r^6/720
// = 2.2e-15; relative error < 1e-14: measured 2.6e-15 against std::exp on 2e7 points of [-700, 0],
// where the degree-11 polynomial without the table gave 8.8e-15; 5 polynomial steps instead of 11;
// ~12 % faster with AVX2). Arguments below -700 are clamped (e^-700 ~ 1e-304 is negligible next to
// the row's largest term, which is 1; 2^k stays normal).
inline V4d exp_non_positive(V4d x) {
  constexpr double kShifter = 0x1.8p52;  // adding it rounds to an integer, kept in the low bits
  const V4d lo = {-700.0, -700.0, -700.0, -700.0};
  x = x < lo ? lo : x;
  const V4d t = x * 46.166241308446828 + kShifter;  // 32 / ln2
  const V4d n = t - kShifter;
  // ln2 / 32 = hi + lo, hi with 16 significant bits (n hi is exact: |n| <= 32317).
  const V4d r = (x - n * (0.693145751953125 / 32.0)) - n * (1.42860682030941723212e-6 / 32.0);
  V4d p = r * (1.0 / 120.0) + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  const V4i ni = std::bit_cast<V4i>(t) - std::bit_cast<std::int64_t>(kShifter);
  const V4i j = ni & 31;
  const V4i tab = {kExp2Table.bits[j[0]], kExp2Table.bits[j[1]], kExp2Table.bits[j[2]],
                   kExp2Table.bits[j[3]]};
  const V4i bits = tab + ((ni >> 5) << 52);
  return p * std::bit_cast<V4d>(bits);
}

// e[j] = exp(k (|x - y_j|^2 - min_j |x - y_j|^2)) for the len centroids y (D rows of stride
// `stride` from `y`, D = 2 or 3); returns the sum (>= 1) and the minimum squared distance in
// *d2min. e must hold len rounded up to a multiple of 4.
SAI_CPD_KERNEL double gauss_row(const double* y, long stride, int d, const double* x, int len,
                                double k, double* e, double* d2min) {
  const int padded = (len + 3) & ~3;
  const double* y0 = y;
  const double* y1 = y + stride;
  const double* y2 = d == 3 ? y + 2 * stride : y1;
  const double inf = std::numeric_limits<double>::infinity();
  V4d mn = {inf, inf, inf, inf};
  int j = 0;
  for (; j + 4 <= len; j += 4) {
    const V4d a = load4(y0 + j) - x[0];
    const V4d b = load4(y1 + j) - x[1];
    V4d s = a * a + b * b;
    if (d == 3) {
      const V4d c = load4(y2 + j) - x[2];
      s += c * c;
    }
    mn = s < mn ? s : mn;
    store4(e + j, s);
  }
  double m = std::min(std::min(mn[0], mn[1]), std::min(mn[2], mn[3]));
  for (; j < len; ++j) {
    double s = (y0[j] - x[0]) * (y0[j] - x[0]) + (y1[j] - x[1]) * (y1[j] - x[1]);
    if (d == 3) s += (y2[j] - x[2]) * (y2[j] - x[2]);
    e[j] = s;
    m = std::min(m, s);
  }
  for (; j < padded; ++j) e[j] = inf;  // e^-inf is clamped to e^-700
  V4d sum = {0.0, 0.0, 0.0, 0.0};
  for (j = 0; j < padded; j += 4) {
    const V4d v = exp_non_positive((load4(e + j) - m) * k);
    sum += v;
    store4(e + j, v);
  }
  *d2min = m;
  return (sum[0] + sum[1]) + (sum[2] + sum[3]);  // the padding adds e^-700 ~ 1e-304 each
}

// acc_r[j] += e[j] * f_r for rows r = 0..rows-1 of acc (stride `stride`).
SAI_CPD_KERNEL void accumulate_row(double* acc, long stride, int rows, const double* f,
                                   const double* e, int len) {
  for (int r = 0; r < rows; ++r) {
    double* a = acc + r * stride;
    const double fr = f[r];
    int j = 0;
    for (; j + 4 <= len; j += 4) store4(a + j, load4(a + j) + load4(e + j) * fr);
    for (; j < len; ++j) a[j] += e[j] * fr;
  }
}

// The E-step's Gauss transform, truncated with a bound: for target x_n only the centroids y_m with
// |x_n - y_m|^2 <= u_n + 2 sigma^2 ln(M / truncation) are evaluated, where u_n >= the nearest
// centroid's squared distance. Each skipped term is below truncation / M times the row's largest
// term, so a row's skipped mass is at most `truncation` times its kept mass (relative error <=
// truncation in P1, Pt1, PX and the objective). The centroids are sorted along their widest
// axis, so a row's evaluated centroids are one contiguous run and the run is evaluated with the
// vectorised exp; the targets are visited in order along the same axis, so the run's ends (and the
// nearest-centroid guess) move a few places from one target to the next instead of being found
// by binary searches (which cost ~15 % of a registration). Each row is scaled by its largest term
// (log-sum-exp), so far points never underflow to 0/0. truncation = 0: every term, exactly.
void e_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& ty, double sigma2, double w,
            double truncation, EStep& out, EStepWorkspace& ws) {
  const int n = static_cast<int>(x.rows());
  const int m = static_cast<int>(ty.rows());
  const int d = static_cast<int>(x.cols());
  // Outlier term c = (2 pi sigma^2)^(D/2) w / (1 - w) M / N, kept as its log.
  const double log_c = w > 0.0 ? 0.5 * d * std::log(2.0 * std::numbers::pi * sigma2) +
                                     std::log(w / (1.0 - w)) +
                                     std::log(static_cast<double>(m) / static_cast<double>(n))
                               : -std::numeric_limits<double>::infinity();
  const double k = -0.5 / sigma2;
  int axis = 0;
  double range = -1.0;
  for (int j = 0; j < d; ++j) {
    const double r = ty.col(j).maxCoeff() - ty.col(j).minCoeff();
    if (r > range) {
      range = r;
      axis = j;
    }
  }
  const double span = truncation > 0.0
                          ? 2.0 * sigma2 * std::log(static_cast<double>(m) / truncation)
                          : std::numeric_limits<double>::infinity();
  const bool windowed = span < range * range;  // otherwise every centroid is within reach
  // The centroids move little from one iteration to the next, so the previous order (same axis)
  // is re-sorted by insertion, O(M + displacements), to the same order std::sort gives (the key
  // with the index as tie-break is a strict total order).
  const auto before = [&](int a, int b) {
    return ty(a, axis) < ty(b, axis) || (ty(a, axis) == ty(b, axis) && a < b);
  };
  if (!windowed || ws.order_axis != axis || static_cast<int>(ws.order.size()) != m) {
    ws.order.resize(m);
    for (int j = 0; j < m; ++j) ws.order[j] = j;
    if (windowed) std::sort(ws.order.begin(), ws.order.end(), before);
  } else {
    for (int j = 1; j < m; ++j) {
      const int v = ws.order[j];
      int i = j;
      for (; i > 0 && before(v, ws.order[i - 1]); --i) ws.order[i] = ws.order[i - 1];
      ws.order[i] = v;
    }
  }
  ws.order_axis = windowed ? axis : -1;
  ws.ys.resize(d, m);
  for (int j = 0; j < m; ++j) {
    for (int dd = 0; dd < d; ++dd) ws.ys(dd, j) = ty(ws.order[j], dd);
  }
  ws.acc.setZero(1 + d, m);
  ws.work.resize(m + 4);
  out.pt1.resize(n);
  const double* key = ws.ys.row(axis).data();
  double nll = 0.0;
  double xi[3] = {0.0, 0.0, 0.0};
  double f[4];
  // Windowed: the targets in order along the sort axis too, so each window bound moves a few
  // places from the previous target's (the same bounds as binary searches, without them).
  const int xaxis = windowed ? axis : -1;
  if (ws.xaxis != xaxis || static_cast<int>(ws.xorder.size()) != n) {
    ws.xorder.resize(n);
    for (int i = 0; i < n; ++i) ws.xorder[i] = i;
    if (windowed) {
      std::sort(ws.xorder.begin(), ws.xorder.end(), [&](int a, int b) {
        return x(a, axis) < x(b, axis) || (x(a, axis) == x(b, axis) && a < b);
      });
    }
    ws.xaxis = xaxis;
  }
  int pos = 0, lo = 0, hi = m;
  for (int ii = 0; ii < n; ++ii) {
    const int i = ws.xorder[ii];
    for (int dd = 0; dd < d; ++dd) xi[dd] = x(i, dd);
    if (windowed) {
      const double xa = x(i, axis);
      while (pos < m && key[pos] < xa) ++pos;  // lower_bound: xa does not decrease
      double u = std::numeric_limits<double>::infinity();
      for (int j = std::max(0, pos - 2); j < std::min(m, pos + 2); ++j) {
        double d2 = 0.0;
        for (int dd = 0; dd < d; ++dd) d2 += (ws.ys(dd, j) - x(i, dd)) * (ws.ys(dd, j) - x(i, dd));
        u = std::min(u, d2);
      }
      const double r = std::sqrt(u + span);
      // lo: the first key >= xa - r; hi: the first key > xa + r (lower / upper bound).
      while (lo < m && key[lo] < xa - r) ++lo;
      while (lo > 0 && key[lo - 1] >= xa - r) --lo;
      while (hi < m && key[hi] <= xa + r) ++hi;
      while (hi > 0 && key[hi - 1] > xa + r) --hi;
      hi = std::max(hi, lo);
    }
    const int len = hi - lo;
    double d2min = 0.0;
    const double s =
        gauss_row(ws.ys.data() + lo, ws.ys.cols(), d, xi, len, k, ws.work.data(), &d2min);
    const double a = k * d2min;  // log of the row's largest term
    // Row denominator e^a s + c = e^a (s + e^b), b = log c - a.
    const double b = log_c - a;
    double scale, log_den;
    if (b < 700.0) {
      const double den = s + std::exp(b);
      scale = 1.0 / den;
      log_den = a + std::log(den);
    } else {  // the outlier term dominates: this point is far from every centroid
      scale = std::exp(-b);
      log_den = log_c + std::log1p(s * scale);
    }
    nll -= log_den;
    out.pt1(i) = s * scale;
    f[0] = scale;
    for (int dd = 0; dd < d; ++dd) f[1 + dd] = xi[dd] * scale;
    accumulate_row(ws.acc.data() + lo, ws.acc.cols(), 1 + d, f, ws.work.data(), len);
  }
  out.p1.resize(m);
  out.px.resize(m, d);
  for (int j = 0; j < m; ++j) {
    out.p1(ws.order[j]) = ws.acc(0, j);
    for (int dd = 0; dd < d; ++dd) out.px(ws.order[j], dd) = ws.acc(1 + dd, j);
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

// Non-rigid kernel of the centres y: dense G or its low-rank Nystroem factor F (G ~ F F^T).
struct Kernel {
  Eigen::MatrixXd g, f;
};

Kernel make_kernel(CpdTransform transform, const Eigen::MatrixXd& y, const CpdOptions& o) {
  Kernel kn;
  if (transform != CpdTransform::kNonRigid) return kn;
  const int m = static_cast<int>(y.rows());
  const int d = static_cast<int>(y.cols());
  if (o.kernel == GaussKernel::kDirect) {
    kn.g = gauss_kernel(y, y, o.beta);
    return kn;
  }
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
  kn.f.resize(m, static_cast<int>(keep.size()));
  for (size_t j = 0; j < keep.size(); ++j) {
    kn.f.col(static_cast<int>(j)) =
        c * es.eigenvectors().col(keep[j]) / std::sqrt(es.eigenvalues()(keep[j]));
  }
  return kn;
}

// One M-step of Myronenko & Song 2010 on the level's (x, y) from the E-step sums e, updating r's
// transformation, r.transformed (= T(y)) and sigma2. false: affine with a rank-deficient source
// (r unchanged).
bool m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, CpdTransform transform,
            const CpdOptions& o, const Kernel& kn, const EStep& e, double& sigma2, CpdResult& r,
            int* rank) {
  const int d = static_cast<int>(x.cols());
  const double xpx = (e.pt1.asDiagonal() * x).cwiseProduct(x).sum();  // tr(X^T d(Pt1) X)
  if (transform == CpdTransform::kNonRigid) {
    const Eigen::VectorXd p1 = e.p1.cwiseMax(1e-12);
    const Eigen::VectorXd dg = (o.lambda * sigma2) * p1.cwiseInverse();
    const Eigen::MatrixXd rhs = p1.cwiseInverse().asDiagonal() * e.px - y;
    Eigen::MatrixXd gw;
    if (o.kernel == GaussKernel::kDirect) {
      Eigen::MatrixXd a = kn.g;
      a.diagonal() += dg;
      r.coefficients = a.llt().solve(rhs);
      gw = kn.g * r.coefficients;
    } else {
      // Woodbury: (F F^T + D)^-1 = D^-1 - D^-1 F (I + F^T D^-1 F)^-1 F^T D^-1, O(M k^2).
      // I + F^T D^-1 F as a symmetric rank update (lower triangle, all LLT reads): half a GEMM.
      const Eigen::VectorXd dinv = dg.cwiseInverse();
      const Eigen::MatrixXd dr = dinv.asDiagonal() * rhs;
      const Eigen::MatrixXd sf = dinv.cwiseSqrt().asDiagonal() * kn.f;
      Eigen::MatrixXd inner = Eigen::MatrixXd::Identity(kn.f.cols(), kn.f.cols());
      inner.selfadjointView<Eigen::Lower>().rankUpdate(sf.transpose());
      r.coefficients = dr - dinv.asDiagonal() * (kn.f * inner.llt().solve(kn.f.transpose() * dr));
      gw = kn.f * (kn.f.transpose() * r.coefficients);
    }
    r.transformed = y + gw;
    const double t1 = (e.px.cwiseProduct(r.transformed)).sum();
    const double t2 = (e.p1.asDiagonal() * r.transformed).cwiseProduct(r.transformed).sum();
    sigma2 = (xpx - 2.0 * t1 + t2) / (e.np * d);
    return true;
  }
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
    sigma2 =
        o.scale ? (xx - r.scale * tr_ar) / (e.np * d) : (xx - 2.0 * tr_ar + tr_yy) / (e.np * d);
  } else {
    Eigen::FullPivLU<Eigen::MatrixXd> lu(yy);
    if (lu.rank() < d) {
      *rank = static_cast<int>(lu.rank());
      return false;
    }
    r.linear = a * lu.inverse();
    sigma2 = (xx - (a * r.linear.transpose()).trace()) / (e.np * d);
  }
  r.translation = mu_x - r.linear * mu_y;
  r.transformed = (y * r.linear.transpose()).rowwise() + r.translation.transpose();
  return true;
}

// Mean nearest-neighbour distance within p (a sweep along the first axis: O(n log n) for curves).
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

Eigen::MatrixXd every_kth(const Eigen::MatrixXd& p, int k) {
  const int rows = (static_cast<int>(p.rows()) + k - 1) / k;
  Eigen::MatrixXd out(rows, p.cols());
  for (int i = 0; i < rows; ++i) out.row(i) = p.row(i * k);
  return out;
}

// A coarse level needs this many target and source points (fewer: the full problem is cheap).
constexpr long kCoarseMinPoints = 32;
// A coarse level also ends when its objective's relative change falls below this (or the
// `tolerance`, if larger): it has then done its job, which is only a starting point.
constexpr double kCoarseTolerance = 1e-4;
// SQUAREM: the largest step length |alpha| (1 = the plain EM step). Measured on the benchmark
// (E-steps to convergence): 2 -> 27, 3 -> 26, 4 -> 25, 6 or 8 -> 32, 16 -> 32 with every
// extrapolation rejected (the annealing sigma^2 overshoots); without SQUAREM 29.
constexpr double kSquaremMaxStep = 4.0;

// One resolution of the coarse-to-fine schedule: every `factor`-th target and source point.
struct Level {
  Eigen::MatrixXd x, y;        // empty for the full level (factor 1): use the inputs
  double refine_sigma2 = 0.0;  // go to the next finer level once sigma^2 < this
  int factor = 1;
};

// The coarse levels, coarsest first (see CpdOptions::coarse_levels; none for non-rigid), then the
// full problem. A level is kept only while sigma^2 is above its switch point and that point is
// above the next finer level's.
std::vector<Level> make_levels(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                               CpdTransform transform, const CpdOptions& o, double sigma2) {
  std::vector<Level> levels;
  const long smallest = std::min(x.rows(), y.rows());
  const int top = transform == CpdTransform::kNonRigid ? 0 : o.coarse_levels;
  if (top < 1 || smallest / 2 < kCoarseMinPoints) {
    levels.emplace_back();
    return levels;
  }
  const double h = std::max(mean_spacing(x), mean_spacing(y));
  for (int l = top; l >= 1; --l) {
    const int f = 1 << l;
    if (smallest / f < kCoarseMinPoints) continue;
    Level lv;
    lv.factor = f;
    lv.refine_sigma2 = std::pow(o.coarse_switch * f * h, 2);
    if (!(h > 0.0) || !(sigma2 > lv.refine_sigma2)) continue;
    lv.x = every_kth(x, f);
    lv.y = every_kth(y, f);
    levels.push_back(std::move(lv));
  }
  levels.emplace_back();
  return levels;
}

// EM from r.transformed (= T(y)) and sigma2, updating both, r's transformation and r.iterations.
// Coarse-to-fine: the iterations run on the coarsest level whose refine_sigma2 sigma^2 is still
// above, moving to the next finer one when sigma^2 falls below it (or the level's objective
// stalls); the stopping rule is only tested on the full problem.
Result<CpdStop> run_em(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, CpdTransform transform,
                       const CpdOptions& o, std::int64_t start_ns, double& sigma2, CpdResult& r) {
  const std::vector<Level> levels = make_levels(x, y, transform, o, sigma2);
  const Kernel kn = make_kernel(transform, y, o);
  std::size_t li = 0;
  auto lx = [&](std::size_t i) -> const Eigen::MatrixXd& {
    return levels[i].factor == 1 ? x : levels[i].x;
  };
  auto ly = [&](std::size_t i) -> const Eigen::MatrixXd& {
    return levels[i].factor == 1 ? y : levels[i].y;
  };
  if (levels.size() > 1) r.transformed = ly(0);  // T = identity so far
  EStep e;
  EStepWorkspace ws;
  double prev = std::numeric_limits<double>::infinity();
  CpdStop stop = CpdStop::kIterations;
  auto refine = [&] {  // rigid / affine: T(y) of the next level's source
    r.transformed = (ly(li + 1) * r.linear.transpose()).rowwise() + r.translation.transpose();
    ++li;
    ws = EStepWorkspace{};
    prev = std::numeric_limits<double>::infinity();
  };
  // SQUAREM (full level, rigid / affine): theta = (linear map, translation, log sigma^2).
  const bool squarem = o.accelerate && transform != CpdTransform::kNonRigid;
  struct Theta {
    Eigen::MatrixXd linear, rotation;
    Eigen::VectorXd translation;
    double scale = 1.0, log_s2 = 0.0;
  };
  auto save = [&](Theta& t) {
    t.linear = r.linear;
    t.rotation = r.rotation;
    t.translation = r.translation;
    t.scale = r.scale;
    t.log_s2 = std::log(sigma2);
  };
  auto load = [&](const Theta& t) {
    r.linear = t.linear;
    r.rotation = t.rotation;
    r.translation = t.translation;
    r.scale = t.scale;
    sigma2 = std::exp(t.log_s2);
    r.transformed = (y * r.linear.transpose()).rowwise() + r.translation.transpose();
  };
  Theta t0, t1, t2;
  int phase = 0;         // 0: at theta0 (E-step done); 1: at theta1 = F(theta0); 2: extrapolated
  double nll1 = 0.0;     // the objective at theta1
  bool pending = false;  // r holds the extrapolated theta (not an M-step's output)
  while (r.iterations < o.max_iterations) {
    const bool coarse = li + 1 < levels.size();
    e_step(lx(li), r.transformed, sigma2, o.w, o.truncation, e, ws);
    r.objective = e.neg_log_likelihood;
    ++r.iterations;
    r.coarse_iterations += coarse;
    if (phase == 2) {
      if (!(r.objective <= nll1)) {  // not monotone: back to the EM step theta2 = F(theta1)
        load(t2);
        pending = false;
        phase = 0;
        prev = nll1;
        continue;
      }
      // Accepted. No stopping test: the change from theta1 is not one EM step's.
      prev = r.objective;
    } else {
      const double tol = coarse ? std::max(o.tolerance, kCoarseTolerance) : o.tolerance;
      if (std::abs(prev - r.objective) <= tol * std::abs(r.objective)) {
        if (!coarse) {
          stop = CpdStop::kConverged;
          break;
        }
        refine();
        continue;
      }
      prev = r.objective;
    }
    if (!(e.np > 1e-12)) {
      if (!coarse) {
        stop = CpdStop::kDegenerate;
        break;
      }
      refine();
      continue;
    }
    const bool accel = squarem && !coarse;
    if (accel) {
      if (phase == 1) {
        nll1 = r.objective;
        save(t1);
      } else {
        save(t0);
      }
    }
    double s2 = sigma2;
    int rank = 0;
    if (!m_step(lx(li), ly(li), transform, o, kn, e, s2, r, &rank)) {
      if (!coarse) {
        return make_error(ErrorCode::kInvalidArgument,
                          "CPD affine: the source points are collinear/coplanar (rank " +
                              std::to_string(rank) + " < " + std::to_string(x.cols()) +
                              "); use the rigid transformation instead");
      }
      refine();  // a degenerate subsample: the full source decides
      continue;
    }
    pending = false;
    sigma2 = s2;
    if (!(sigma2 > o.min_sigma2) || !std::isfinite(sigma2)) {
      if (!coarse) {
        sigma2 = o.min_sigma2;
        stop = CpdStop::kConverged;  // exact fit (noise-free)
        break;
      }
      sigma2 = levels[li].refine_sigma2;  // the subsample fits exactly: refine from there
    }
    if (accel) {
      if (phase != 1) {
        phase = 1;
      } else {
        // theta2 = F(theta1) is in r. Step alpha = -|r| / |v| (Varadhan & Roland's SqS3), with
        // r = theta1 - theta0, v = theta2 - 2 theta1 + theta0; alpha = -1 gives theta2.
        save(t2);
        const Eigen::MatrixXd rl = t1.linear - t0.linear,
                              vl = t2.linear - 2 * t1.linear + t0.linear;
        const Eigen::VectorXd rt = t1.translation - t0.translation,
                              vt = t2.translation - 2 * t1.translation + t0.translation;
        const double rs = t1.log_s2 - t0.log_s2, vs = t2.log_s2 - 2 * t1.log_s2 + t0.log_s2;
        const double nr = std::sqrt(rl.squaredNorm() + rt.squaredNorm() + rs * rs);
        const double nv = std::sqrt(vl.squaredNorm() + vt.squaredNorm() + vs * vs);
        const double alpha = nv > 0.0 ? std::max(-nr / nv, -kSquaremMaxStep) : -1.0;
        phase = 0;
        if (alpha < -1.0) {
          Theta tx = t2;
          tx.linear = t0.linear - 2 * alpha * rl + alpha * alpha * vl;
          tx.translation = t0.translation - 2 * alpha * rt + alpha * alpha * vt;
          tx.log_s2 = t0.log_s2 - 2 * alpha * rs + alpha * alpha * vs;
          if (tx.linear.allFinite() && tx.translation.allFinite() && std::isfinite(tx.log_s2) &&
              std::exp(tx.log_s2) > o.min_sigma2) {
            load(tx);
            pending = true;
            phase = 2;
          }
        }
      }
    }
    if (coarse && sigma2 < levels[li].refine_sigma2) refine();
    if (o.time_budget_s > 0.0 &&
        static_cast<double>(realtime::monotonic_ns() - start_ns) * 1e-9 > o.time_budget_s) {
      stop = CpdStop::kTimeBudget;
      break;
    }
  }
  if (pending) load(t2);  // stopped before the extrapolated point was tested: the EM step
  // Stopped on a coarse level (iteration cap / time budget): T of the full source.
  if (li + 1 < levels.size()) {
    r.transformed = (y * r.linear.transpose()).rowwise() + r.translation.transpose();
  }
  return stop;
}

Result<CpdResult> finish(CpdResult& r, double sigma2) {
  r.sigma2 = sigma2;
  if (!r.transformed.allFinite()) {
    return make_error(
        ErrorCode::kInternal,
        "CPD: the registration diverged (non-finite result); check the inputs' scale");
  }
  return std::move(r);
}

}  // namespace

std::string_view to_string(CpdStop stop) {
  switch (stop) {
    case CpdStop::kConverged:
      return "converged";
    case CpdStop::kIterations:
      return "iteration cap";
    case CpdStop::kTimeBudget:
      return "time budget";
    case CpdStop::kDegenerate:
      return "degenerate (sigma^2 reached 0)";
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
      !(o.beta > 0.0) || !(o.lambda > 0.0) || o.low_rank < 1 ||
      !(o.truncation >= 0.0 && o.truncation < 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CPD: need 0 <= w < 1, max_iterations >= 1, tolerance >= 0, beta > 0, "
                      "lambda > 0, low_rank >= 1, 0 <= truncation < 1");
  }
  if (o.coarse_levels < 0 || o.coarse_levels > 8 ||
      !(o.coarse_switch > 0.0 && std::isfinite(o.coarse_switch))) {
    return make_error(ErrorCode::kInvalidArgument, "CPD: need 0 <= coarse_levels <= 8 (got " +
                                                       std::to_string(o.coarse_levels) +
                                                       ") and a finite coarse_switch > 0 (got " +
                                                       std::to_string(o.coarse_switch) + ")");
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

  auto full = run_em(x, y, transform, o, start_ns, sigma2, r);
  if (!full) return std::unexpected(full.error());
  r.stop = *full;
  return finish(r, sigma2);
}

}  // namespace sai::host::skill
