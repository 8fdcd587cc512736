// LatencyHistogram: fixed-bin (1 µs) histogram of latencies / execution times, for the servo
// loop's wake-up latency and execution time (DESIGN.md §3).
//
// Promises:
//  * Storage (max_us bins + one overflow bin) is allocated in the constructor only;
//    record_ns(), reset(), merge() and the queries never allocate and never lock.
//  * record_ns() is O(1). Bin i counts samples in [i, i+1) µs for i in [0, max_us); samples
//    >= max_us µs go to the overflow bin. Negative samples are clamped to 0.
//  * count, min, max and mean are exact (tracked separately from the bins, in ns).
//  * percentile_us(p) uses the nearest-rank method on the bins: rank = max(1, ceil(p/100 * n));
//    the result is the upper edge (i + 1 µs) of the bin holding that rank, clamped to the exact
//    max, so it is an upper bound on the true percentile that is at most 1 µs too high. If the
//    rank falls in the overflow bin the exact max is returned. 0 when the histogram is empty.
// Thread-safety: single writer, not thread-safe. Readers must copy it (copying allocates) after
// the writer stops, or the writer hands out a copy/snapshot (e.g. via a TripleBuffer at low
// rate, or by merge() into a reader-owned histogram of the same size).
#pragma once

#include <cstdint>
#include <vector>

namespace sai::realtime {

class LatencyHistogram {
 public:
  struct Summary {
    std::uint64_t count = 0;
    std::uint64_t overflow = 0;
    double min_us = 0.0;
    double p50_us = 0.0;
    double p99_us = 0.0;
    double p999_us = 0.0;
    double max_us = 0.0;
    double mean_us = 0.0;
  };

  // max_us: bins cover [0, max_us) µs; values below 1 are raised to 1.
  explicit LatencyHistogram(std::int64_t max_us = 10000);

  void record_ns(std::int64_t ns) noexcept;

  std::uint64_t count() const noexcept { return count_; }
  std::uint64_t overflow_count() const noexcept { return overflow_; }
  // Exact extremes in ns; 0 when empty.
  std::int64_t min_ns() const noexcept { return count_ == 0 ? 0 : min_ns_; }
  std::int64_t max_ns() const noexcept { return count_ == 0 ? 0 : max_ns_; }
  // Exact mean in ns; 0 when empty.
  double mean_ns() const noexcept;

  // p in [0, 100] (clamped; NaN treated as 0). See the header comment for the method.
  double percentile_us(double p) const noexcept;

  // Number of bins (== max_us given to the constructor, at least 1) and one bin's count.
  std::int64_t max_us() const noexcept { return static_cast<std::int64_t>(bins_.size()); }
  std::uint64_t bin(std::int64_t i) const noexcept;

  void reset() noexcept;

  // Adds other's samples. Bins beyond this histogram's range, and other's overflow, land in
  // this overflow bin; min/max/mean stay exact. Histograms of equal max_us merge losslessly.
  void merge(const LatencyHistogram& other) noexcept;

  Summary summary() const noexcept;

 private:
  std::vector<std::uint64_t> bins_;
  std::uint64_t overflow_ = 0;
  std::uint64_t count_ = 0;
  std::int64_t sum_ns_ = 0;  // enough for ~9e18 ns in total (292 years of latency)
  std::int64_t min_ns_ = 0;
  std::int64_t max_ns_ = 0;
};

}  // namespace sai::realtime
