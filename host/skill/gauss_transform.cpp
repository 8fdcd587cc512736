#include "host/skill/gauss_transform.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numbers>
#include <vector>

namespace sai::host::skill {
namespace {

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
// file) does not matter as long as no V4d crosses a call: a helper compiled for the baseline ISA
// returns a V4d in memory, the avx2 clone expects it in ymm0. So the helpers are always_inline
// (at -O0, a Debug build, they were real calls and gauss_row's avx2 clone crashed) and the vector
// casts use __builtin_bit_cast, not the std::bit_cast function template.
#pragma GCC diagnostic ignored "-Wpsabi"
#define SAI_VEC_INLINE [[gnu::always_inline]] inline
using V4d = double __attribute__((vector_size(32)));
using V4i = std::int64_t __attribute__((vector_size(32)));

SAI_VEC_INLINE V4d load4(const double* p) {
  V4d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
SAI_VEC_INLINE void store4(double* p, V4d v) { std::memcpy(p, &v, sizeof v); }

// 2^(j/32), j = 0..31, as bit patterns (correctly rounded by exp2; 2^k is added to the exponent).
// Filled at static initialisation; only read by the E-steps.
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
SAI_VEC_INLINE V4d exp_non_positive(V4d x) {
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
  const V4i ni = __builtin_bit_cast(V4i, t) - std::bit_cast<std::int64_t>(kShifter);
  const V4i j = ni & 31;
  const V4i tab = {kExp2Table.bits[j[0]], kExp2Table.bits[j[1]], kExp2Table.bits[j[2]],
                   kExp2Table.bits[j[3]]};
  const V4i bits = tab + ((ni >> 5) << 52);
  return p * __builtin_bit_cast(V4d, bits);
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

// The E-step's Gauss transform, truncated with a bound (truncation 0: every term, exactly): for
// target x_n only the centroids y_m with |x_n - y_m|^2 <= u_n + 2 sigma^2 ln(M / truncation) are
// evaluated, where u_n >= the nearest centroid's squared distance. Each skipped term is below
// truncation / M times the row's largest term, so a row's skipped mass is at most `truncation`
// times its kept mass (relative error <= truncation in P1, Pt1, PX and the objective). The
// centroids are sorted along their widest axis, so a row's evaluated centroids are one contiguous
// run and the run is evaluated with the vectorised exp; the targets are visited in order along the
// same axis, so the run's ends (and the nearest-centroid guess) move a few places from one target
// to the next instead of being found by binary searches (which cost ~15 % of a registration). Each
// row is scaled by its largest term (log-sum-exp), so far points never underflow to 0/0. truncation
// = 0: every term, exactly.
void e_step_windowed(const Eigen::MatrixXd& x, const Eigen::MatrixXd& ty, double sigma2, double w,
                     double truncation, EStepSums& out, EStepWorkspace& ws) {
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

}  // namespace

// Every term: the windowed pass with no window (the centroids and targets in their own order).
class DirectGaussTransform final : public GaussTransform {
 public:
  void e_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& ty, double sigma2, double w,
              EStepSums& out) override {
    e_step_windowed(x, ty, sigma2, w, 0.0, out, ws_);
  }
  void reset() override { ws_ = EStepWorkspace{}; }

 private:
  EStepWorkspace ws_;
};

class TruncatedGaussTransform final : public GaussTransform {
 public:
  explicit TruncatedGaussTransform(double truncation) : truncation_(truncation) {}
  void e_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& ty, double sigma2, double w,
              EStepSums& out) override {
    e_step_windowed(x, ty, sigma2, w, truncation_, out, ws_);
  }
  void reset() override { ws_ = EStepWorkspace{}; }

 private:
  double truncation_;
  EStepWorkspace ws_;
};

std::unique_ptr<GaussTransform> make_gauss_transform(double truncation) {
  if (truncation > 0.0) return std::make_unique<TruncatedGaussTransform>(truncation);
  return std::make_unique<DirectGaussTransform>();
}

}  // namespace sai::host::skill
