#include "shared/realtime/clock.hpp"

#include <gtest/gtest.h>

#include <cstdint>

#include "support/alloc_counter.hpp"

namespace sai::realtime {
namespace {

TEST(Clock, TimespecRoundTrip) {
  for (std::int64_t ns :
       {std::int64_t{0}, std::int64_t{1}, std::int64_t{999'999'999}, std::int64_t{1'000'000'000},
        std::int64_t{1'234'567'890'123}, std::int64_t{-1}, std::int64_t{-1'500'000'000}}) {
    const timespec ts = to_timespec(ns);
    EXPECT_GE(ts.tv_nsec, 0) << ns;
    EXPECT_LT(ts.tv_nsec, 1'000'000'000) << ns;
    EXPECT_EQ(to_ns(ts), ns);
  }
  const timespec ts = to_timespec(1'234'567'890'123);
  EXPECT_EQ(ts.tv_sec, 1234);
  EXPECT_EQ(ts.tv_nsec, 567'890'123);
  const timespec neg = to_timespec(-1);
  EXPECT_EQ(neg.tv_sec, -1);
  EXPECT_EQ(neg.tv_nsec, 999'999'999);
}

TEST(Clock, MonotonicNeverGoesBack) {
  std::int64_t prev = monotonic_ns();
  for (int i = 0; i < 10'000; ++i) {
    const std::int64_t now = monotonic_ns();
    ASSERT_GE(now, prev);
    prev = now;
  }
}

TEST(Clock, SleepUntilReturnsZeroAndTimeAdvances) {
  // Behaviour only: never an upper bound on how long it took (the VM stalls at random).
  const std::int64_t start = monotonic_ns();
  const std::int64_t deadline = start + 2'000'000;  // 2 ms
  EXPECT_EQ(sleep_until_ns(deadline), 0);
  EXPECT_GE(monotonic_ns(), deadline);
  // A deadline in the past returns at once, still with 0.
  EXPECT_EQ(sleep_until_ns(start - 1'000'000), 0);
}

TEST(PeriodicTimer, RealWaitReturnsNonNegativeLatency) {
  PeriodicTimer timer(1'000'000, monotonic_ns() + 1'000'000);
  for (int i = 0; i < 3; ++i) {
    const std::int64_t deadline = timer.next_deadline();
    EXPECT_GE(timer.wait(), 0);
    EXPECT_GE(monotonic_ns(), deadline);
    timer.advance();
    EXPECT_GT(timer.next_deadline(), deadline);
    EXPECT_EQ((timer.next_deadline() - timer.start_ns()) % timer.period_ns(), 0);
  }
  EXPECT_EQ(timer.last_error(), 0);
}

TEST(PeriodicTimer, FirstDeadlineIsStart) {
  PeriodicTimer timer(1000, 5000);
  EXPECT_EQ(timer.next_deadline(), 5000);
  EXPECT_EQ(timer.period_ns(), 1000);
}

TEST(PeriodicTimer, OnTimeAdvanceMovesOnePeriod) {
  PeriodicTimer timer(1000, 0);
  EXPECT_EQ(timer.advance(100), 0);
  EXPECT_EQ(timer.next_deadline(), 1000);
  EXPECT_EQ(timer.advance(1100), 0);
  EXPECT_EQ(timer.next_deadline(), 2000);
  EXPECT_EQ(timer.skipped_total(), 0u);
}

TEST(PeriodicTimer, MissedDeadlineSkipsToTheNextOne) {
  PeriodicTimer timer(1000, 0);
  // Work ran until 1999: the next deadline (1000) has passed; 2000 is the next one.
  EXPECT_EQ(timer.advance(1999), 1);
  EXPECT_EQ(timer.next_deadline(), 2000);
}

TEST(PeriodicTimer, DeadlineExactlyNowIsNotMissed) {
  PeriodicTimer timer(1000, 0);
  EXPECT_EQ(timer.advance(1000), 0);
  EXPECT_EQ(timer.next_deadline(), 1000);
  EXPECT_EQ(timer.advance(3000), 1);  // 2000 passed; 3000 is now
  EXPECT_EQ(timer.next_deadline(), 3000);
  EXPECT_EQ(timer.skipped_total(), 1u);
}

TEST(PeriodicTimer, OverrunSkipsMissedPeriodsKeepingPhase) {
  PeriodicTimer timer(1000, 250);
  EXPECT_EQ(timer.advance(300), 0);
  EXPECT_EQ(timer.next_deadline(), 1250);
  // Stall until 5800: deadlines 2250, 3250, 4250, 5250 are missed; 6250 is the next one.
  EXPECT_EQ(timer.advance(5800), 4);
  EXPECT_EQ(timer.next_deadline(), 6250);
  EXPECT_EQ((timer.next_deadline() - 250) % 1000, 0);
  EXPECT_EQ(timer.advance(5900), 0);
  EXPECT_EQ(timer.next_deadline(), 7250);
  EXPECT_EQ(timer.advance(106'250), 98);  // 8250 .. 105250 missed; 106250 is now
  EXPECT_EQ(timer.next_deadline(), 106'250);
  EXPECT_EQ(timer.skipped_total(), 102u);
}

TEST(PeriodicTimer, EarlyNowNeverSkips) {
  PeriodicTimer timer(1000, 0);
  EXPECT_EQ(timer.advance(-50'000), 0);
  EXPECT_EQ(timer.next_deadline(), 1000);
}

// A fake clock for the injected TimerClock: sleeping jumps the fake time to the deadline
// plus a programmable latency.
std::int64_t g_fake_now = 0;
std::int64_t g_fake_latency = 0;
int g_sleeps = 0;

TEST(PeriodicTimer, InjectedClockDrivesWaitAndAdvance) {
  g_fake_now = 10'000;
  g_fake_latency = 0;
  g_sleeps = 0;
  TimerClock fake;
  fake.now_ns = []() noexcept { return g_fake_now; };
  fake.sleep_until_ns = [](std::int64_t abs_ns) noexcept {
    ++g_sleeps;
    if (g_fake_now < abs_ns) g_fake_now = abs_ns;
    g_fake_now += g_fake_latency;
    return 0;
  };
  PeriodicTimer timer(1000, 10'000, fake);

  g_fake_latency = 30;
  EXPECT_EQ(timer.wait(), 30);
  EXPECT_EQ(timer.advance(), 0);
  EXPECT_EQ(timer.next_deadline(), 11'000);

  // The "work" stalls for 3.5 periods.
  g_fake_latency = 0;
  EXPECT_EQ(timer.wait(), 0);
  g_fake_now += 3500;             // now 14500
  EXPECT_EQ(timer.advance(), 3);  // 12000, 13000, 14000 skipped; the next cycle is at 15000
  EXPECT_EQ(timer.next_deadline(), 15'000);
  EXPECT_EQ(timer.wait(), 0);  // it sleeps to the deadline instead of starting late
  EXPECT_EQ(g_sleeps, 3);
  EXPECT_EQ(timer.skipped_total(), 3u);
}

TEST(PeriodicTimer, InjectedSleepErrorIsKept) {
  TimerClock fake;
  fake.now_ns = []() noexcept { return std::int64_t{0}; };
  fake.sleep_until_ns = [](std::int64_t) noexcept { return 22; };  // EINVAL
  PeriodicTimer timer(1000, 0, fake);
  (void)timer.wait();
  EXPECT_EQ(timer.last_error(), 22);
}

TEST(PeriodicTimer, CreateValidatesPeriod) {
  auto bad = PeriodicTimer::create(0, 0);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.error().message.find("period_ns 0"), std::string::npos) << bad.error().message;
  auto good = PeriodicTimer::create(500, 7);
  ASSERT_TRUE(good.has_value());
  EXPECT_EQ(good->next_deadline(), 7);
}

TEST(PeriodicTimer, AdvanceAndClockDoNotAllocate) {
  PeriodicTimer timer(1000, 0);
  test::AllocationGuard g;
  for (std::int64_t i = 0; i < 1000; ++i) (void)timer.advance(i * 1700);
  (void)monotonic_ns();
  (void)sleep_until_ns(0);
  EXPECT_EQ(g.count(), 0u);
}

}  // namespace
}  // namespace sai::realtime
