// One percentile definition for every figure sai prints (p50 / p99 / ...): the nearest-rank
// method, as LatencyHistogram::percentile_us uses on its bins, so figures from sai-rt's
// histograms, saictl, sai-skills and the benches are comparable.
//
// Promises:
//  * nearest_rank(n, p): the 1-based rank max(1, ceil(p/100 * n)) for n >= 1 samples, p clamped
//    to [0, 100] (NaN counts as 0); 0 when n == 0.
//  * percentile(sorted, p): the sample at that rank of an ascending-sorted range; 0 when empty.
//  * summarize(values): count, p50, p99, max (and min) of unsorted values (copies and sorts them).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace sai::stats {

std::uint64_t nearest_rank(std::uint64_t n, double p) noexcept;

double percentile(std::span<const double> sorted, double p) noexcept;

struct Percentiles {
  std::size_t n = 0;
  double min = 0.0;
  double p50 = 0.0;
  double p99 = 0.0;
  double max = 0.0;
};

Percentiles summarize(std::vector<double> values);

}  // namespace sai::stats
