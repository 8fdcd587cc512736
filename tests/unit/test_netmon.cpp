// netmon deadline detector: fires once after lambda_deadline, reconnects, inter-arrival stats.
#include "host/netmon/deadline_detector.hpp"

#include <gtest/gtest.h>

namespace sai::host::netmon {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(DeadlineDetector, FiresOnceAfterTheDeadlineAndReconnects) {
  DeadlineDetector d;                               // 50 ms
  EXPECT_EQ(d.poll(1000 * kMs), LinkEvent::kNone);  // nothing before the first sample
  EXPECT_FALSE(d.connected());
  std::int64_t t = 0;
  for (int i = 0; i < 10; ++i, t += 10 * kMs) {
    EXPECT_EQ(d.on_sample(t), LinkEvent::kNone);
    EXPECT_EQ(d.poll(t + 5 * kMs), LinkEvent::kNone);
  }
  const std::int64_t last = t - 10 * kMs;
  EXPECT_EQ(d.poll(last + 50 * kMs), LinkEvent::kNone);  // exactly at the deadline: not yet
  EXPECT_EQ(d.poll(last + 51 * kMs), LinkEvent::kDropout);
  EXPECT_TRUE(d.in_dropout());
  EXPECT_EQ(d.poll(last + 200 * kMs), LinkEvent::kNone);  // once
  EXPECT_EQ(d.on_sample(last + 300 * kMs), LinkEvent::kReconnected);
  EXPECT_TRUE(d.connected());
  const auto s = d.stats();
  EXPECT_EQ(s.count, 10);
  EXPECT_EQ(s.dropouts, 1);
  EXPECT_NEAR(s.min_ms, 10.0, 1e-9);
  EXPECT_NEAR(s.max_ms, 300.0, 1e-9);
  EXPECT_NEAR(s.mean_ms, (9 * 10.0 + 300.0) / 10.0, 1e-9);
  EXPECT_GT(s.stddev_ms, 0.0);
}

TEST(DeadlineDetector, CustomDeadlineAndOutOfOrderSamples) {
  DeadlineDetector d(20 * kMs);
  d.on_sample(100 * kMs);
  EXPECT_EQ(d.on_sample(90 * kMs), LinkEvent::kNone);
  EXPECT_EQ(d.stats().out_of_order, 1);
  EXPECT_EQ(d.poll(121 * kMs), LinkEvent::kDropout);
  d.reset();
  EXPECT_EQ(d.stats().dropouts, 0);
  EXPECT_EQ(d.deadline_ns(), 20 * kMs);
}

TEST(NetworkMonitor, OneDetectorPerOperator) {
  NetworkMonitor mon;
  mon.on_sample("alice", 0);
  mon.on_sample("bob", 0);
  mon.on_sample("bob", 40 * kMs);
  std::vector<std::pair<std::string, LinkEvent>> events;
  mon.poll(60 * kMs, [&](const std::string& id, LinkEvent e) { events.emplace_back(id, e); });
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].first, "alice");
  EXPECT_EQ(events[0].second, LinkEvent::kDropout);
  ASSERT_NE(mon.find("bob"), nullptr);
  EXPECT_TRUE(mon.find("bob")->connected());
  EXPECT_EQ(mon.find("carol"), nullptr);
  EXPECT_EQ(mon.on_sample("alice", 70 * kMs), LinkEvent::kReconnected);
}

}  // namespace
}  // namespace sai::host::netmon
