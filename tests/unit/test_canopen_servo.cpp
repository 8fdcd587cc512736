// The servo loop on the canopen HAL with emulated drives (issue 17 §4): zero allocations per
// cycle on the servo thread (the allocation test for this backend), a joint goal and a Cartesian
// goal through NMPC-MP reached over the full CANopen path, e-stop -> drive quick stop and reset,
// a heartbeat loss -> Fault(hal-fault) with the node in the fault code and the flight recorder.
// Real time (the emulator is a thread): waits on observable state, never asserts timing.
#define EIGEN_RUNTIME_NO_MALLOC
#include <cmath>

#include <gtest/gtest.h>

#include "rt/nmpc/nmpc_planner.hpp"
#include "rt/plan/planner_thread.hpp"
#include "rt/servo/servo_loop.hpp"
#include "rt/servo/servo_thread.hpp"
#include "support/alloc_counter.hpp"
#include "support/canopen_rig.hpp"
#include "support/wait.hpp"

namespace sai::rt {
namespace {

using hal::socketcan::DriveState;
using hal::socketcan::FaultKind;
using test::CanopenRig;

ServoOptions servo_options() {
  ServoOptions o = ServoOptions::from_config(test::jaco2_model().servo);
  o.hal_stale_ms = 500;  // the VM stalls; the HAL's own TPDO limit is under test elsewhere
  return o;
}

struct Stepper {
  explicit Stepper(ServoLoop& l) : loop(l) { next = realtime::monotonic_ns(); }
  void step() {
    next += 1'000'000;
    const std::int64_t now = realtime::monotonic_ns();
    if (next < now) next = now;  // overrun: skip, like the servo thread
    realtime::sleep_until_ns(next);
    loop.step(realtime::monotonic_ns());
  }
  ServoLoop& loop;
  std::int64_t next;
};

TEST(CanopenServo, StepDoesNotAllocateWithTheCanopenHal) {
  CanopenRig r(test::jaco2_model());
  const auto& arm = test::jaco2_model().arms[0];
  ServoLoop loop(arm, servo_options(), *r.arm);
  Stepper st(loop);
  loop.post_event(EventType::kEnable);
  for (int i = 0; i < 200; ++i) st.step();  // bring the drives to Operation Enabled first
  Setpoint sp;
  std::uint64_t allocs = 0;
  {
    test::AllocationGuard guard;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int i = 0; i < 3000; ++i) {
      if (i % 10 == 0) {
        sp.stamp_ns = realtime::monotonic_ns();
        sp.seq = static_cast<std::uint64_t>(i + 1);
        for (int j = 0; j < 7; ++j)
          sp.velocity[static_cast<std::size_t>(j)] = 0.1 * std::sin(i * 1e-3 + j);
        loop.submit_setpoint(sp);
      }
      if (i == 1500) loop.post_event(EventType::kEstop);
      if (i == 2000) loop.post_event(EventType::kReset);
      st.step();
    }
    Eigen::internal::set_is_malloc_allowed(true);
    allocs = guard.count();
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_EQ(loop.state(), SafetyState::kEnabled) << to_string(loop.reason());
  EXPECT_GT(r.arm->stats().syncs, 3000u);
  EXPECT_GT(r.arm->stats().tpdos, 2u * 7u * 2500u);
}

TEST(CanopenServo, ReachesAJointGoal) {
  CanopenRig r(test::jaco2_model());
  const auto& arm = test::jaco2_model().arms[0];
  ServoLoop loop(arm, servo_options(), *r.arm);
  Stepper st(loop);
  loop.post_event(EventType::kEnable);
  std::array<double, 7> goal{};
  for (int j = 0; j < 7; ++j)
    goal[static_cast<std::size_t>(j)] =
        arm.home[static_cast<std::size_t>(j)] + (j % 2 ? -0.2 : 0.25);
  double err = 1e9;
  for (int i = 0; i < 20000 && err > 2e-3; ++i) {
    const auto& s = loop.last_snapshot();
    if (i % 10 == 0) {
      Setpoint sp;
      err = 0.0;
      for (int j = 0; j < 7; ++j) {
        const double e =
            goal[static_cast<std::size_t>(j)] - s.position[static_cast<std::size_t>(j)];
        err = std::max(err, std::abs(e));
        sp.velocity[static_cast<std::size_t>(j)] = std::clamp(2.0 * e, -0.4, 0.4);
      }
      sp.stamp_ns = realtime::monotonic_ns();
      sp.seq = static_cast<std::uint64_t>(i + 1);
      loop.submit_setpoint(sp);
      if (i < 100) err = 1e9;  // not before the first samples
    }
    st.step();
    ASSERT_NE(loop.state(), SafetyState::kFault)
        << to_string(loop.reason()) << " "
        << r.arm->describe_fault(loop.last_snapshot().hal_fault_code);
  }
  EXPECT_LT(err, 2e-3);
  // The drives (not only the master) are where the servo loop thinks.
  for (int j = 0; j < 7; ++j) {
    const auto& u = r.config.arms[0].joints[static_cast<std::size_t>(j)].units;
    EXPECT_NEAR(u.from_counts(r.emulator->position(j + 1)), goal[static_cast<std::size_t>(j)], 5e-3)
        << j;
  }
}

TEST(CanopenServo, ReachesACartesianGoalThroughNmpc) {
  if (test::under_emulator()) {
    // Under qemu-aarch64 each plan gets a fiftieth of its native iterations within its time
    // budget: after 40 s the arm was still 0.33 m from the goal (2e-2 needed).
    GTEST_SKIP() << "the NMPC planner thread at 100 Hz needs native compute speed";
  }
  const auto& model = test::jaco2_model();
  CanopenRig r(model);
  ServoLoop loop(model.arms[0], servo_options(), *r.arm);
  auto planner = nmpc::NmpcPlanner::create(model, 0, nullptr);
  ASSERT_TRUE(planner.has_value()) << planner.error().message;
  ServoThreadOptions so;
  so.thread = {"sai-servo", 0, -1};
  ServoThread servo({&loop}, so);
  ASSERT_TRUE(servo.start().has_value());
  PlannerThreadOptions po;
  po.rate_hz = 100.0;
  po.thread = {"sai-plan-arm", 0, -1};
  PlannerThread pt(loop, **planner, po);
  ASSERT_TRUE(pt.start().has_value());
  loop.post_event(EventType::kEnable);
  GoalPose goal;
  goal.position = {0.3, 0.3, 0.6};
  kinematics::ChainState fk;
  model.arms[0].chain.forward(model.arms[0].home, fk);
  const Eigen::Quaterniond q(fk.ee.linear());
  goal.orientation = {q.w(), q.x(), q.y(), q.z()};
  double err = 1e9;
  ServoSnapshot s;
  // Bounded by 40 s times SAI_TEST_TIME_SCALE (support/wait.hpp; the sanitizer stages set it).
  const auto t_end = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(test::scaled(40.0)));
  for (std::uint64_t seq = 1; std::chrono::steady_clock::now() < t_end; ++seq) {
    goal.stamp_ns = realtime::monotonic_ns();
    goal.seq = seq;
    pt.submit_goal(goal);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (!loop.latest_snapshot(s)) continue;
    if (s.state == SafetyState::kFault) break;
    model.arms[0].chain.forward(std::span<const double>(s.position.data(), 7), fk);
    err = (fk.ee.translation() - Eigen::Vector3d(0.3, 0.3, 0.6)).norm();
    if (err < 0.01) break;
  }
  pt.request_stop();
  pt.join();
  servo.request_stop();
  servo.join();
  EXPECT_NE(s.state, SafetyState::kFault)
      << to_string(s.reason) << " " << r.arm->describe_fault(s.hal_fault_code);
  EXPECT_LT(err, 0.02);
}

TEST(CanopenServo, EstopQuickStopsTheDrivesAndResetResumes) {
  CanopenRig r(test::jaco2_model());
  const auto& arm = test::jaco2_model().arms[0];
  ServoLoop loop(arm, servo_options(), *r.arm);
  Stepper st(loop);
  loop.post_event(EventType::kEnable);
  auto stream = [&](double v, int cycles) {
    for (int i = 0; i < cycles; ++i) {
      if (i % 10 == 0) {
        Setpoint sp;
        sp.velocity.fill(0.0);
        sp.velocity[0] = v;
        sp.stamp_ns = realtime::monotonic_ns();
        sp.seq = static_cast<std::uint64_t>(i + 1);
        loop.submit_setpoint(sp);
      }
      st.step();
    }
  };
  stream(0.3, 800);
  ASSERT_EQ(loop.state(), SafetyState::kEnabled);
  ASSERT_EQ(r.emulator->state(1), DriveState::kOperationEnabled);
  loop.post_event(EventType::kEstop);
  bool quick_stopped = false;
  for (int i = 0; i < 5000 && !quick_stopped; ++i) {
    st.step();
    quick_stopped = r.emulator->state(1) == DriveState::kQuickStopActive;
  }
  EXPECT_TRUE(quick_stopped);
  EXPECT_EQ(loop.state(), SafetyState::kHold);
  EXPECT_EQ(loop.reason(), Reason::kEstop);
  stream(0.3, 100);  // ignored while latched
  EXPECT_EQ(r.emulator->state(1), DriveState::kQuickStopActive);
  loop.post_event(EventType::kReset);
  bool resumed = false;
  for (int k = 0; k < 20 && !resumed; ++k) {
    stream(0.2, 200);
    resumed = loop.state() == SafetyState::kEnabled &&
              r.emulator->state(1) == DriveState::kOperationEnabled;
  }
  EXPECT_TRUE(resumed) << to_string(loop.state()) << " " << to_string(loop.reason());
}

TEST(CanopenServo, HeartbeatLossEndsInFaultWithTheNodeAndTheFlightRecord) {
  CanopenRig r(test::jaco2_model());
  const auto& arm = test::jaco2_model().arms[0];
  ServoLoop loop(arm, servo_options(), *r.arm);
  Stepper st(loop);
  loop.post_event(EventType::kEnable);
  for (int i = 0; i < 300; ++i) st.step();
  r.emulator->stop_heartbeat(6);
  for (int i = 0; i < 20000 && loop.state() != SafetyState::kFault; ++i) st.step();
  ASSERT_EQ(loop.state(), SafetyState::kFault);
  EXPECT_EQ(loop.reason(), Reason::kHalFault);
  const std::uint32_t code = loop.last_snapshot().hal_fault_code;
  EXPECT_EQ(hal::socketcan::fault_kind(code), FaultKind::kHeartbeat);
  EXPECT_EQ(hal::socketcan::fault_node(code), 6);
  ASSERT_TRUE(loop.flight_recorder().frozen());
  const auto recs = loop.flight_recorder().snapshot();
  ASSERT_FALSE(recs.empty());
  EXPECT_EQ(recs.back().hal_fault_code, code);
  // Heartbeats back, reset: Ready again.
  r.emulator->stop_heartbeat(6, false);
  for (int i = 0; i < 200; ++i) st.step();
  loop.post_event(EventType::kReset);
  for (int i = 0; i < 200; ++i) st.step();
  EXPECT_EQ(loop.state(), SafetyState::kReady) << to_string(loop.reason());
}

}  // namespace
}  // namespace sai::rt
