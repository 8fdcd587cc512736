// ServoThread on the real clock with the mock HAL. Asserts behaviour only (overruns counted,
// phase kept, stop brings the arm to rest), never absolute timing: this VM stalls at random.
#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "hal/mock/mock_arm.hpp"
#include "rt/servo/servo_thread.hpp"
#include "shared/realtime/clock.hpp"
#include "support/test_arm.hpp"
#include "support/wait.hpp"

namespace sai::rt {
namespace {

TEST(ServoThread, DelayedHalReadCountsOverrunsAndKeepsPhase) {
  auto arm = test::make_test_arm(3, true);
  hal::MockArm hal(3, 0);
  ServoLoop loop(arm, ServoOptions{}, hal);
  ServoThreadOptions opts;
  opts.thread.priority = 0;  // no SCHED_FIFO needed for this behaviour
  ServoThread thread({&loop}, opts);
  ASSERT_TRUE(thread.start().has_value());
  ASSERT_TRUE(test::wait_until([&] { return thread.cycles() >= 50; }));
  const auto before = thread.overruns();
  const auto reads = hal.reads();
  // One read that takes 5.5 periods; then 50 more cycles run.
  hal.inject(hal::MockArm::Fault::kReadDelay, 1, 5'500'000);
  ASSERT_TRUE(test::wait_until([&] { return hal.reads() >= reads + 50; }));
  thread.request_stop();
  thread.join();
  EXPECT_GE(thread.overruns() - before, 4u);
  // Phase: every deadline is start + k * period.
  EXPECT_EQ((thread.last_deadline_ns() - thread.start_ns()) % thread.period_ns(), 0);
  EXPECT_GT(thread.cycles(), 50u);
  EXPECT_GT(thread.timing().wakeup.count, 50u);
  EXPECT_EQ(thread.timing().exec.count, thread.timing().wakeup.count);
  EXPECT_GE(thread.timing().exec.max_us, 5000.0);  // the delayed cycle was measured
}

TEST(ServoThread, StopBringsMovingArmToRest) {
  auto arm = test::make_test_arm(3, true, 1.0, 5.0, 200.0);
  hal::MockArm hal(3, 200000);
  ServoLoop loop(arm, ServoOptions{}, hal);
  ServoThreadOptions opts;
  opts.thread.priority = 0;
  ServoThread thread({&loop}, opts);
  ASSERT_TRUE(thread.start().has_value());
  loop.post_event(EventType::kEnable);
  std::uint64_t seq = 0;
  for (int i = 0; i < 50; ++i) {
    Setpoint sp;
    sp.velocity = {0.8, -0.8, 0.5};
    sp.stamp_ns = realtime::monotonic_ns();
    sp.seq = ++seq;
    loop.submit_setpoint(sp);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  thread.request_stop();
  thread.join();
  EXPECT_TRUE(loop.stopped());
  ASSERT_GT(hal.command_count(), 0u);
  const auto last = hal.commands().back();
  for (int j = 0; j < 3; ++j) EXPECT_EQ(last.velocity[static_cast<std::size_t>(j)], 0.0);
}

// Exit path: an arm still moving when the stop timeout passes (a Hold deceleration far too low
// to stop within it) is braked at its full acc_max, and the HAL is disabled before the thread
// leaves -- never a moving, enabled arm left behind.
TEST(ServoThread, StopTimeoutBrakesToZeroAndDisablesTheHal) {
  auto arm = test::make_test_arm(3, true, 1.0, 5.0, 200.0);
  hal::MockArm hal(3, 200000);
  ServoOptions so;
  so.stop_decel_scale = 0.001;  // 0.005 rad/s^2: 160 s to stop from 0.8 rad/s
  ServoLoop loop(arm, so, hal);
  ServoThreadOptions opts;
  opts.thread.priority = 0;
  opts.stop_timeout_s = 0.05;
  ServoThread thread({&loop}, opts);
  ASSERT_TRUE(thread.start().has_value());
  loop.post_event(EventType::kEnable);
  std::uint64_t seq = 0;
  ServoSnapshot snap;
  for (int i = 0; i < 10000 && std::abs(snap.command[0]) < 0.79; ++i) {  // up to speed
    Setpoint sp;
    sp.velocity = {0.8, -0.8, 0.5};
    sp.stamp_ns = realtime::monotonic_ns();
    sp.seq = ++seq;
    loop.submit_setpoint(sp);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    loop.latest_snapshot(snap);
  }
  ASSERT_GT(std::abs(snap.command[0]), 0.79);
  thread.request_stop();
  thread.join();
  EXPECT_EQ(thread.forced_stops(), 1u);
  EXPECT_TRUE(loop.stopped());
  EXPECT_FALSE(hal.enabled());
  ASSERT_GT(hal.command_count(), 0u);
  const auto last = hal.commands().back();
  for (int j = 0; j < 3; ++j) EXPECT_EQ(last.velocity[static_cast<std::size_t>(j)], 0.0);
}

TEST(ServoThread, RejectsOverlongThreadName) {
  auto arm = test::make_test_arm();
  hal::MockArm hal(3, 0);
  ServoLoop loop(arm, ServoOptions{}, hal);
  ServoThreadOptions opts;
  opts.thread.name = "this-name-is-too-long";
  ServoThread thread({&loop}, opts);
  auto r = thread.start();
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("longer than 15"), std::string::npos);
}

}  // namespace
}  // namespace sai::rt
