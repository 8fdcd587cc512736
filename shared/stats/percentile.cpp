#include "shared/stats/percentile.hpp"

#include <algorithm>
#include <cmath>

namespace sai::stats {

std::uint64_t nearest_rank(std::uint64_t n, double p) noexcept {
  if (n == 0) return 0;
  if (!(p > 0.0)) p = 0.0;  // also catches NaN
  if (p > 100.0) p = 100.0;
  // The 1e-9 slack stops p*n/100 landing just above an integer through rounding (e.g. 99.9% of
  // 1000 = 999.0000000001) and picking one rank too high.
  auto rank = static_cast<std::uint64_t>(std::ceil(p / 100.0 * static_cast<double>(n) - 1e-9));
  return std::clamp<std::uint64_t>(rank, 1, n);
}

double percentile(std::span<const double> sorted, double p) noexcept {
  if (sorted.empty()) return 0.0;
  return sorted[static_cast<std::size_t>(nearest_rank(sorted.size(), p) - 1)];
}

Percentiles summarize(std::vector<double> values) {
  Percentiles r;
  r.n = values.size();
  if (values.empty()) return r;
  std::sort(values.begin(), values.end());
  r.min = values.front();
  r.p50 = percentile(values, 50.0);
  r.p99 = percentile(values, 99.0);
  r.max = values.back();
  return r;
}

}  // namespace sai::stats
