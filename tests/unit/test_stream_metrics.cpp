// libsai_client's StreamMetrics (tools/client/stream_metrics.hpp), the figures of `saictl stream`
// computed from telemetry frames: tracking error while streaming only, delivery latency once per
// goal sequence number, the dropout window's travel / path errors / goal steps, and the shared
// mode's modes and driving skill.
#include "tools/client/stream_metrics.hpp"

#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace sai::client {
namespace {

// A straight path along y from (0, 0, 0) to (0, 1, 0) over 1 s.
std::vector<TrajectorySample> path() {
  std::vector<TrajectorySample> p;
  for (int i = 0; i <= 10; ++i) p.push_back({0.1 * i, {0.0, 0.1 * i, 0.0}});
  return p;
}

v1::Frame state(double x, double y, std::optional<std::array<double, 3>> goal = std::nullopt,
                std::uint64_t goal_seq = 0, std::uint64_t sample_ns = 0,
                std::uint64_t received_ns = 0) {
  v1::Frame f;
  auto* a = f.mutable_robot_state()->add_arms();
  a->set_arm("arm");
  a->mutable_ee_pose()->mutable_position()->set_x(x);
  a->mutable_ee_pose()->mutable_position()->set_y(y);
  if (goal) {
    a->set_goal_active(true);
    a->mutable_goal()->mutable_position()->set_x((*goal)[0]);
    a->mutable_goal()->mutable_position()->set_y((*goal)[1]);
    a->mutable_goal()->mutable_position()->set_z((*goal)[2]);
  }
  a->set_goal_seq(goal_seq);
  a->set_goal_sample_stamp_ns(sample_ns);
  a->set_goal_received_stamp_ns(received_ns);
  // Another arm's state is ignored.
  auto* other = f.mutable_robot_state()->add_arms();
  other->set_arm("other");
  other->mutable_ee_pose()->mutable_position()->set_x(5.0);
  return f;
}

v1::Frame skill(const std::string& mode, const std::string& name, double latency_us = 0.0) {
  v1::Frame f;
  auto* s = f.mutable_skill_status();
  s->set_mode(mode);
  s->set_skill(name);
  s->set_switch_latency_us(latency_us);
  return f;
}

TEST(StreamMetrics, TrackingErrorOnlyWhileStreaming) {
  StreamMetrics m("arm", path(), -1.0, -1.0);
  m.observe(state(0.5, 0.5), -1.0);  // before: not counted
  m.set_streaming(true);
  m.observe(state(0.03, 0.2, std::array<double, 3>{0.0, 0.2, 0.0}), 0.2);
  m.observe(state(0.04, 0.5, std::array<double, 3>{0.0, 0.5, 0.0}), 0.5);
  m.set_streaming(false);
  m.observe(state(0.5, 0.5), 1.5);  // after: not counted
  const auto r = m.report();
  EXPECT_EQ(r.telemetry, 2u);
  EXPECT_NEAR(r.path_error_max_m, 0.04, 1e-12);
  EXPECT_NEAR(r.path_error_rms_m, std::sqrt((0.03 * 0.03 + 0.04 * 0.04) / 2), 1e-12);
  EXPECT_NEAR(r.lag_m.p50, 0.03, 1e-12);  // nearest rank of {0.03, 0.04}
  EXPECT_EQ(r.drop_travel_m, 0.0);        // no dropout window
}

TEST(StreamMetrics, DeliveryCountsEachGoalSequenceOnce) {
  StreamMetrics m("arm", path(), -1.0, -1.0);
  m.observe(state(0, 0, std::nullopt, 1, 1'000'000, 1'300'000), 0.0);  // 300 us
  m.observe(state(0, 0, std::nullopt, 1, 1'000'000, 1'300'000), 0.1);  // same goal again
  m.observe(state(0, 0, std::nullopt, 2, 2'000'000, 2'100'000), 0.2);  // 100 us
  m.observe(state(0, 0, std::nullopt, 3, 0, 5'000'000), 0.3);          // no sample stamp: skipped
  const auto r = m.report();
  EXPECT_EQ(r.delivery_us.n, 2u);
  EXPECT_DOUBLE_EQ(r.delivery_us.p50, 100.0);
  EXPECT_DOUBLE_EQ(r.delivery_us.p99, 300.0);
}

TEST(StreamMetrics, DropoutWindowAndSharedMode) {
  StreamMetrics m("arm", path(), 0.4, 0.6);  // dropout [0.4, 0.6) s; hand-back until 2.6 s
  m.set_streaming(true);
  m.observe(skill("direct", ""), 0.1);
  m.observe(state(0.0, 0.3, std::array<double, 3>{0.0, 0.3, 0.0}), 0.3);
  m.observe(skill("skill", "S", 1500.0), 0.45);
  m.observe(state(0.0, 0.4, std::array<double, 3>{0.01, 0.4, 0.0}), 0.45);
  m.observe(state(0.02, 0.5, std::array<double, 3>{0.02, 0.5, 0.0}), 0.55);
  m.observe(skill("takeover", "W"), 0.7);  // a later skill does not replace the one in the window
  m.observe(state(0.0, 0.8, std::array<double, 3>{0.0, 0.9, 0.0}), 0.7);  // hand-back: goal step
  m.observe(skill("direct", ""), 3.0);
  m.observe(state(0.0, 1.0, std::array<double, 3>{0.0, 3.0, 0.0}), 3.0);  // after 2.6 s: ignored
  const auto r = m.report();
  // Travel inside the window, from the last position seen before it.
  EXPECT_NEAR(r.drop_travel_m, 0.1 + std::hypot(0.02, 0.1), 1e-12);
  EXPECT_NEAR(r.drop_path_error_max_m, 0.02, 1e-12);
  EXPECT_NEAR(r.drop_goal_path_error_max_m, 0.02, 1e-12);
  EXPECT_NEAR(r.goal_step_max_m, std::hypot(0.02, 0.4), 1e-12);
  EXPECT_EQ(r.modes, (std::vector<std::string>{"direct", "skill", "takeover", "direct"}));
  EXPECT_EQ(r.skill, "S");
  EXPECT_DOUBLE_EQ(r.switch_latency_max_us, 1500.0);
}

}  // namespace
}  // namespace sai::client
