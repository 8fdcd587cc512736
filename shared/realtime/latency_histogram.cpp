#include "shared/realtime/latency_histogram.hpp"

#include "shared/stats/percentile.hpp"

#include <algorithm>
#include <cmath>

namespace sai::realtime {

namespace {
constexpr std::int64_t kNsPerUs = 1000;
}  // namespace

LatencyHistogram::LatencyHistogram(std::int64_t max_us)
    : bins_(static_cast<std::size_t>(std::max<std::int64_t>(max_us, 1)), 0) {}

void LatencyHistogram::record_ns(std::int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  const std::int64_t bin_index = ns / kNsPerUs;
  if (bin_index < static_cast<std::int64_t>(bins_.size())) {
    ++bins_[static_cast<std::size_t>(bin_index)];
  } else {
    ++overflow_;
  }
  if (count_ == 0) {
    min_ns_ = ns;
    max_ns_ = ns;
  } else {
    min_ns_ = std::min(min_ns_, ns);
    max_ns_ = std::max(max_ns_, ns);
  }
  ++count_;
  sum_ns_ += ns;
}

double LatencyHistogram::mean_ns() const noexcept {
  return count_ == 0 ? 0.0 : static_cast<double>(sum_ns_) / static_cast<double>(count_);
}

std::uint64_t LatencyHistogram::bin(std::int64_t i) const noexcept {
  if (i < 0 || i >= static_cast<std::int64_t>(bins_.size())) return 0;
  return bins_[static_cast<std::size_t>(i)];
}

double LatencyHistogram::percentile_us(double p) const noexcept {
  if (count_ == 0) return 0.0;
  if (!(p > 0.0)) p = 0.0;  // also catches NaN
  if (p > 100.0) p = 100.0;
  const double max_us = static_cast<double>(max_ns_) / static_cast<double>(kNsPerUs);
  // Nearest rank, 1-based: the one definition of shared/stats/percentile.hpp.
  const std::uint64_t rank = stats::nearest_rank(count_, p);
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    cumulative += bins_[i];
    if (cumulative >= rank) return std::min(static_cast<double>(i + 1), max_us);
  }
  return max_us;  // rank lies in the overflow bin
}

void LatencyHistogram::reset() noexcept {
  std::fill(bins_.begin(), bins_.end(), 0);
  overflow_ = 0;
  count_ = 0;
  sum_ns_ = 0;
  min_ns_ = 0;
  max_ns_ = 0;
}

void LatencyHistogram::merge(const LatencyHistogram& other) noexcept {
  if (other.count_ == 0) return;
  const std::size_t common = std::min(bins_.size(), other.bins_.size());
  for (std::size_t i = 0; i < common; ++i) bins_[i] += other.bins_[i];
  for (std::size_t i = common; i < other.bins_.size(); ++i) overflow_ += other.bins_[i];
  overflow_ += other.overflow_;
  if (count_ == 0) {
    min_ns_ = other.min_ns_;
    max_ns_ = other.max_ns_;
  } else {
    min_ns_ = std::min(min_ns_, other.min_ns_);
    max_ns_ = std::max(max_ns_, other.max_ns_);
  }
  count_ += other.count_;
  sum_ns_ += other.sum_ns_;
}

LatencyHistogram::Summary LatencyHistogram::summary() const noexcept {
  Summary s;
  s.count = count_;
  s.overflow = overflow_;
  s.min_us = static_cast<double>(min_ns()) / static_cast<double>(kNsPerUs);
  s.max_us = static_cast<double>(max_ns()) / static_cast<double>(kNsPerUs);
  s.mean_us = mean_ns() / static_cast<double>(kNsPerUs);
  s.p50_us = percentile_us(50.0);
  s.p99_us = percentile_us(99.0);
  s.p999_us = percentile_us(99.9);
  return s;
}

}  // namespace sai::realtime
