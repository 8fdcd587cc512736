#include "shared/realtime/latency_histogram.hpp"

#include <gtest/gtest.h>

#include <cstdint>

#include "support/alloc_counter.hpp"

namespace sai::realtime {
namespace {

TEST(LatencyHistogram, EmptyIsAllZero) {
  LatencyHistogram h(100);
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.overflow_count(), 0u);
  EXPECT_EQ(h.min_ns(), 0);
  EXPECT_EQ(h.max_ns(), 0);
  EXPECT_EQ(h.mean_ns(), 0.0);
  EXPECT_EQ(h.percentile_us(50), 0.0);
  const auto s = h.summary();
  EXPECT_EQ(s.count, 0u);
  EXPECT_EQ(s.p99_us, 0.0);
}

TEST(LatencyHistogram, BinsAreOneMicrosecond) {
  LatencyHistogram h(10);
  h.record_ns(0);
  h.record_ns(999);
  h.record_ns(1000);
  h.record_ns(9999);
  EXPECT_EQ(h.bin(0), 2u);
  EXPECT_EQ(h.bin(1), 1u);
  EXPECT_EQ(h.bin(9), 1u);
  EXPECT_EQ(h.overflow_count(), 0u);
  EXPECT_EQ(h.max_us(), 10);
}

TEST(LatencyHistogram, ExactMinMaxMean) {
  LatencyHistogram h(1000);
  h.record_ns(1500);
  h.record_ns(2500);
  h.record_ns(12345);
  EXPECT_EQ(h.count(), 3u);
  EXPECT_EQ(h.min_ns(), 1500);
  EXPECT_EQ(h.max_ns(), 12345);
  EXPECT_DOUBLE_EQ(h.mean_ns(), (1500.0 + 2500.0 + 12345.0) / 3.0);
}

TEST(LatencyHistogram, NegativeClampsToZero) {
  LatencyHistogram h(10);
  h.record_ns(-5000);
  EXPECT_EQ(h.count(), 1u);
  EXPECT_EQ(h.bin(0), 1u);
  EXPECT_EQ(h.min_ns(), 0);
  EXPECT_EQ(h.max_ns(), 0);
}

TEST(LatencyHistogram, UniformDistributionPercentiles) {
  // One sample in the middle of each bin 0..999 µs: value (i + 0.5) µs.
  LatencyHistogram h(2000);
  for (int i = 0; i < 1000; ++i) h.record_ns(i * 1000 + 500);
  // Nearest rank r = ceil(p/100 * 1000) is sample r - 1, in bin r - 1, upper edge r µs.
  EXPECT_DOUBLE_EQ(h.percentile_us(50), 500.0);
  EXPECT_DOUBLE_EQ(h.percentile_us(99), 990.0);
  EXPECT_DOUBLE_EQ(h.percentile_us(99.9), 999.0);
  EXPECT_DOUBLE_EQ(h.percentile_us(10), 100.0);
  EXPECT_DOUBLE_EQ(h.percentile_us(0), 1.0);  // rank 1: bin 0, upper edge 1 µs
  // p100 is the max: bin 999's upper edge (1000 µs) clamped to the exact max 999.5 µs.
  EXPECT_DOUBLE_EQ(h.percentile_us(100), 999.5);
  // Out-of-range p is clamped.
  EXPECT_DOUBLE_EQ(h.percentile_us(150), 999.5);
  EXPECT_DOUBLE_EQ(h.percentile_us(-3), 1.0);
}

TEST(LatencyHistogram, ConstantDistribution) {
  LatencyHistogram h(100);
  for (int i = 0; i < 500; ++i) h.record_ns(42'300);
  // Every percentile lies in bin 42; the upper edge (43) is clamped to the exact max 42.3.
  EXPECT_DOUBLE_EQ(h.percentile_us(1), 42.3);
  EXPECT_DOUBLE_EQ(h.percentile_us(50), 42.3);
  EXPECT_DOUBLE_EQ(h.percentile_us(99.9), 42.3);
  EXPECT_DOUBLE_EQ(h.mean_ns(), 42'300.0);
}

TEST(LatencyHistogram, BimodalTail) {
  // 990 samples at 5.x µs, 10 at 80.x µs: p99 in the low mode, p99.9 in the tail.
  LatencyHistogram h(100);
  for (int i = 0; i < 990; ++i) h.record_ns(5'200);
  for (int i = 0; i < 10; ++i) h.record_ns(80'700);
  EXPECT_DOUBLE_EQ(h.percentile_us(50), 6.0);
  EXPECT_DOUBLE_EQ(h.percentile_us(99), 6.0);  // rank 990 is the last low sample
  EXPECT_DOUBLE_EQ(h.percentile_us(99.1), 80.7);
  EXPECT_DOUBLE_EQ(h.percentile_us(99.9), 80.7);
}

TEST(LatencyHistogram, OverflowBinAndPercentileInOverflowReturnsMax) {
  LatencyHistogram h(10);  // bins cover [0, 10) µs
  for (int i = 0; i < 90; ++i) h.record_ns(2'000);
  for (int i = 0; i < 10; ++i) h.record_ns(50'000 + i);
  EXPECT_EQ(h.count(), 100u);
  EXPECT_EQ(h.overflow_count(), 10u);
  EXPECT_EQ(h.max_ns(), 50'009);
  EXPECT_DOUBLE_EQ(h.percentile_us(90), 3.0);
  EXPECT_DOUBLE_EQ(h.percentile_us(91), 50.009);
  EXPECT_DOUBLE_EQ(h.percentile_us(99), 50.009);
  h.record_ns(10'000);  // exactly max_us is overflow
  EXPECT_EQ(h.overflow_count(), 11u);
}

TEST(LatencyHistogram, Summary) {
  LatencyHistogram h(2000);
  for (int i = 0; i < 1000; ++i) h.record_ns(i * 1000 + 500);
  h.record_ns(5'000'000);  // overflow
  const auto s = h.summary();
  EXPECT_EQ(s.count, 1001u);
  EXPECT_EQ(s.overflow, 1u);
  EXPECT_DOUBLE_EQ(s.min_us, 0.5);
  EXPECT_DOUBLE_EQ(s.max_us, 5000.0);
  EXPECT_DOUBLE_EQ(s.p50_us, h.percentile_us(50));
  EXPECT_DOUBLE_EQ(s.p99_us, h.percentile_us(99));
  EXPECT_DOUBLE_EQ(s.p999_us, h.percentile_us(99.9));
  // Sum of (i + 0.5) µs for i < 1000 is 500000 µs, plus the 5000 µs outlier.
  EXPECT_NEAR(s.mean_us, (500'000.0 + 5'000.0) / 1001.0, 1e-9);
  EXPECT_DOUBLE_EQ(s.mean_us, h.mean_ns() / 1000.0);
}

TEST(LatencyHistogram, Reset) {
  LatencyHistogram h(10);
  h.record_ns(3'000);
  h.record_ns(30'000);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.overflow_count(), 0u);
  EXPECT_EQ(h.bin(3), 0u);
  EXPECT_EQ(h.max_ns(), 0);
  EXPECT_EQ(h.percentile_us(50), 0.0);
  h.record_ns(7'000);
  EXPECT_EQ(h.min_ns(), 7'000);
  EXPECT_EQ(h.max_ns(), 7'000);
}

TEST(LatencyHistogram, MergeEqualSizesIsLossless) {
  LatencyHistogram a(100);
  LatencyHistogram b(100);
  LatencyHistogram both(100);
  for (int i = 0; i < 50; ++i) {
    a.record_ns(i * 1000 + 10);
    both.record_ns(i * 1000 + 10);
  }
  for (int i = 50; i < 120; ++i) {
    b.record_ns(i * 1000 + 20);
    both.record_ns(i * 1000 + 20);
  }
  a.merge(b);
  EXPECT_EQ(a.count(), both.count());
  EXPECT_EQ(a.overflow_count(), both.overflow_count());
  EXPECT_EQ(a.min_ns(), both.min_ns());
  EXPECT_EQ(a.max_ns(), both.max_ns());
  EXPECT_DOUBLE_EQ(a.mean_ns(), both.mean_ns());
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.bin(i), both.bin(i)) << i;
  for (double p : {1.0, 25.0, 50.0, 90.0, 99.0, 100.0}) {
    EXPECT_DOUBLE_EQ(a.percentile_us(p), both.percentile_us(p)) << p;
  }
}

TEST(LatencyHistogram, MergeIntoEmptyAndFromLarger) {
  LatencyHistogram small(10);
  LatencyHistogram large(100);
  large.record_ns(5'000);
  large.record_ns(50'000);   // in range for large, overflow for small
  large.record_ns(500'000);  // overflow for both
  small.merge(large);
  EXPECT_EQ(small.count(), 3u);
  EXPECT_EQ(small.bin(5), 1u);
  EXPECT_EQ(small.overflow_count(), 2u);
  EXPECT_EQ(small.min_ns(), 5'000);
  EXPECT_EQ(small.max_ns(), 500'000);
  LatencyHistogram empty(10);
  small.merge(empty);
  EXPECT_EQ(small.count(), 3u);
}

TEST(LatencyHistogram, RecordDoesNotAllocate) {
  LatencyHistogram h(1000);
  LatencyHistogram other(1000);
  other.record_ns(1);
  test::AllocationGuard g;
  for (std::int64_t i = 0; i < 100'000; ++i) h.record_ns(i * 37);
  (void)h.summary();
  h.merge(other);
  h.reset();
  EXPECT_EQ(g.count(), 0u);
}

}  // namespace
}  // namespace sai::realtime
