// ServoLoop behaviour on the mock HAL with a virtual clock: allocation-free stepping, the
// staleness watchdog, e-stop latching, NaN handling, limit clamping, the state machine.
#define EIGEN_RUNTIME_NO_MALLOC
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "hal/mock/mock_arm.hpp"
#include "hal/mock/mock_ft_sensor.hpp"
#include "rt/servo/servo_loop.hpp"
#include "sim/arm/sim_arm.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_arm.hpp"

namespace sai::rt {
namespace {

constexpr std::int64_t kPeriod = 1'000'000;  // 1 kHz

struct Rig {
  explicit Rig(robot::ArmModel model, ServoOptions opts = {})
      : arm(std::move(model)),
        hal(arm.chain.dof(), 400000, [this] { return now; }),
        loop(arm, opts, hal) {}
  void tick(int n = 1) {
    for (int i = 0; i < n; ++i) {
      now += kPeriod;
      loop.step(now);
    }
  }
  Setpoint sp(double v) {
    Setpoint s;
    for (int j = 0; j < arm.chain.dof(); ++j) s.velocity[static_cast<std::size_t>(j)] = v;
    s.stamp_ns = now;
    s.seq = ++seq;
    return s;
  }
  robot::ArmModel arm;
  std::int64_t now = 1'000'000'000;
  std::uint64_t seq = 0;
  hal::MockArm hal;
  ServoLoop loop;
};

TEST(ServoLoop, EnableThenFreshSetpointEnables) {
  Rig r(test::make_test_arm());
  r.tick();
  EXPECT_EQ(r.loop.state(), SafetyState::kDisabled);
  r.loop.post_event(EventType::kEnable);
  r.tick();
  EXPECT_EQ(r.loop.state(), SafetyState::kReady);
  r.loop.submit_setpoint(r.sp(0.5));
  r.tick();
  EXPECT_EQ(r.loop.state(), SafetyState::kEnabled);
  r.tick(1000);
  EXPECT_EQ(r.loop.state(), SafetyState::kHold);  // 1 s without a new setpoint: stale
  EXPECT_EQ(r.loop.reason(), Reason::kStaleCommand);
}

TEST(ServoLoop, StepDoesNotAllocateOver100kCycles) {
  robot::ArmModel arm = test::make_test_arm(7, true);
  robot::FtSensorModel mount;
  mount.link = 7;
  FtCalibration cal;
  cal.mass_kg = 1.0;
  auto pipeline = FtPipeline::create(mount, cal, 2, 100.0, 1.0);
  ASSERT_TRUE(pipeline.has_value());
  std::int64_t now = 1'000'000'000;
  hal::MockArm hal(7, 0, [&] { return now; });
  hal::MockFtSensor ft([&] { return now; });
  ServoLoop loop(arm, ServoOptions{}, hal, &ft, std::move(*pipeline));
  loop.post_event(EventType::kEnable);
  Setpoint sp;
  std::uint64_t allocs = 0;
  {
    test::AllocationGuard guard;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int i = 0; i < 100000; ++i) {
      now += kPeriod;
      if (i % 10 == 0) {
        sp.stamp_ns = now;
        sp.seq = static_cast<std::uint64_t>(i);
        for (int j = 0; j < 7; ++j)
          sp.velocity[static_cast<std::size_t>(j)] = 0.3 * std::sin(i * 1e-3 + j);
        loop.submit_setpoint(sp);
      }
      if (i == 50000) loop.post_event(EventType::kEstop);
      if (i == 60000) loop.post_event(EventType::kReset);
      if (i == 70000) loop.cancel_goals(now);  // motion authority paths, inside the guard too
      if (i == 75000) loop.request_estop(now);
      if (i == 80000) loop.post_event(EventType::kReset);
      loop.step(now);
    }
    Eigen::internal::set_is_malloc_allowed(true);
    allocs = guard.count();
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_EQ(loop.counters().cycles, 100000u);
  EXPECT_GT(loop.counters().ft_samples, 1000u);  // the F/T pipeline ran inside the loop
  EXPECT_EQ(loop.state(), SafetyState::kEnabled);
}

// The same proof on the digital twin's HAL (sai-rt --hal sim), through the paths that leave the
// normal cycle: NaN setpoints, e-stop and reset, a Fault (the measured position pushed beyond a
// joint limit) that freezes the flight recorder, cycles in Fault; and on the mock HAL a NaN
// sensor sample. Nothing allocates inside the loop; the frozen recorder then dumps (outside the
// loop, as sai-rt's main thread does) the cycles up to the fault.
TEST(ServoLoop, StepDoesNotAllocateOnTheSimHalThroughNaNAndAFaultWithItsDump) {
  robot::ArmModel arm = test::make_test_arm(7, false);
  std::int64_t now = 1'000'000'000;
  sim::SimArm sim(arm, {}, [&] { return now; });
  ServoLoop loop(arm, ServoOptions{}, sim);
  loop.post_event(EventType::kEnable);
  Setpoint sp;
  std::uint64_t allocs = 0;
  std::uint64_t nan_rejected = 0;
  {
    test::AllocationGuard guard;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int i = 0; i < 20000; ++i) {
      now += kPeriod;
      if (i % 10 == 0) {
        sp.stamp_ns = now;
        sp.seq = static_cast<std::uint64_t>(i + 1);
        for (int j = 0; j < 7; ++j)
          sp.velocity[static_cast<std::size_t>(j)] = 0.2 * std::sin(i * 1e-3 + j);
        if (i % 1000 == 500) sp.velocity[3] = std::numeric_limits<double>::quiet_NaN();
        loop.submit_setpoint(sp);
      }
      if (i == 8000) loop.post_event(EventType::kEstop);
      if (i == 9000) loop.post_event(EventType::kReset);
      if (i == 15000) {
        hal::JointArray q = sim.true_position();
        q[2] = arm.limits[2].pos_max + 0.2;  // an encoder jump past the limit
        sim.set_position(std::span<const double>(q.data(), 7));
      }
      loop.step(now);
    }
    nan_rejected = loop.counters().non_finite_inputs;
    Eigen::internal::set_is_malloc_allowed(true);
    allocs = guard.count();
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_EQ(loop.counters().cycles, 20000u);
  EXPECT_GE(nan_rejected, 10u);  // the NaN setpoints reached the loop and were refused
  ASSERT_EQ(loop.state(), SafetyState::kFault);
  const std::string reason = to_string(loop.reason());
  ASSERT_TRUE(loop.flight_recorder().frozen());
  const auto file = std::filesystem::temp_directory_path() /
                    ("sai_servo_alloc_dump_" + std::to_string(::getpid()) + ".csv");
  ASSERT_TRUE(loop.flight_recorder().dump_csv(file, 7).has_value());
  std::ifstream in(file);
  std::string line, last;
  int lines = 0;
  while (std::getline(in, line)) {
    ++lines;
    last = line;
  }
  std::filesystem::remove(file);
  EXPECT_EQ(lines, 1 + 2000);  // header + the full ring: more than 2000 cycles ran before it
  EXPECT_NE(last.find(reason), std::string::npos)
      << "last record: " << last << ", reason " << reason;

  // Mock HAL: a NaN in the measured state faults the arm, also without allocating.
  hal::MockArm mock(7, 0, [&] { return now; });
  ServoLoop mloop(arm, ServoOptions{}, mock);
  mloop.post_event(EventType::kEnable);
  {
    test::AllocationGuard guard;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int i = 0; i < 2000; ++i) {
      now += kPeriod;
      sp.stamp_ns = now;
      sp.seq = static_cast<std::uint64_t>(100000 + i);
      for (int j = 0; j < 7; ++j) sp.velocity[static_cast<std::size_t>(j)] = 0.1;
      mloop.submit_setpoint(sp);
      if (i == 200) mock.inject(hal::MockArm::Fault::kNaN, 50, 1);  // atomics only
      mloop.step(now);
    }
    Eigen::internal::set_is_malloc_allowed(true);
    allocs = guard.count();
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_EQ(mloop.state(), SafetyState::kFault);
  EXPECT_EQ(mloop.reason(), Reason::kNonFiniteInput);
  EXPECT_TRUE(mloop.flight_recorder().frozen());
}

TEST(ServoLoop, StaleCommandRampsToZeroWithinDeceleration) {
  ServoOptions opts;
  opts.stop_decel_scale = 0.5;
  Rig r(test::make_test_arm(3, true, 1.0, 4.0, 400.0), opts);
  r.loop.post_event(EventType::kEnable);
  r.tick();
  // Stream 0.8 rad/s for 1 s.
  for (int i = 0; i < 1000; ++i) {
    if (i % 10 == 0) r.loop.submit_setpoint(r.sp(0.8));
    r.tick();
  }
  ASSERT_NEAR(r.loop.last_snapshot().command[0], 0.8, 1e-9);
  const std::size_t first = r.hal.command_count();
  r.tick(1500);  // no more setpoints
  EXPECT_EQ(r.loop.state(), SafetyState::kHold);
  EXPECT_EQ(r.loop.reason(), Reason::kStaleCommand);
  const auto cmds = r.hal.commands();
  const double decel = 0.5 * 4.0;
  double prev = cmds[first - 1].velocity[0];
  for (std::size_t k = first; k < cmds.size(); ++k) {
    const double v = cmds[k].velocity[0];
    EXPECT_LE(std::abs(v - prev) / 1e-3, decel + 1e-6) << "at command " << k;
    EXPECT_LE(v, prev + 1e-12);  // monotone ramp down, no overshoot
    prev = v;
  }
  EXPECT_NEAR(cmds.back().velocity[0], 0.0, 1e-12);
  // The ramp started within the staleness timeout (100 ms) plus one cycle and took about
  // v / decel = 0.4 s.
  std::size_t started = first;
  while (cmds[started].velocity[0] > 0.8 - 1e-9) ++started;
  EXPECT_LE(started - first, 101u);
}

TEST(ServoLoop, FreshSetpointAfterStaleHoldResumes) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  r.loop.submit_setpoint(r.sp(0.2));
  r.tick(200);
  EXPECT_EQ(r.loop.state(), SafetyState::kHold);
  r.loop.submit_setpoint(r.sp(0.2));
  r.tick();
  EXPECT_EQ(r.loop.state(), SafetyState::kEnabled);
}

TEST(ServoLoop, EstopLatchesUntilReset) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  for (int i = 0; i < 300; ++i) {
    r.loop.submit_setpoint(r.sp(0.5));
    r.tick();
  }
  r.loop.post_event(EventType::kEstop);
  for (int i = 0; i < 2000; ++i) {  // the operator keeps streaming: ignored
    r.loop.submit_setpoint(r.sp(0.5));
    r.tick();
    ASSERT_EQ(r.loop.state(), SafetyState::kHold);
    ASSERT_EQ(r.loop.reason(), Reason::kEstop);
  }
  EXPECT_TRUE(r.loop.estop_latched());
  EXPECT_NEAR(r.loop.last_snapshot().command[0], 0.0, 1e-12);
  r.loop.post_event(EventType::kReset);
  r.tick();
  EXPECT_FALSE(r.loop.estop_latched());
  EXPECT_EQ(r.loop.state(), SafetyState::kReady);
  r.loop.submit_setpoint(r.sp(0.5));
  r.tick();
  EXPECT_EQ(r.loop.state(), SafetyState::kEnabled);
}

TEST(ServoLoop, NaNFromHalFaultsAndNoNonFiniteCommandIsWritten) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  for (int i = 0; i < 200; ++i) {
    r.loop.submit_setpoint(r.sp(0.5));
    r.tick();
  }
  r.hal.inject(hal::MockArm::Fault::kNaN, 50, 1);
  for (int i = 0; i < 2000; ++i) {
    r.loop.submit_setpoint(r.sp(0.5));
    r.tick();
  }
  EXPECT_EQ(r.loop.state(), SafetyState::kFault);
  EXPECT_EQ(r.loop.reason(), Reason::kNonFiniteInput);
  EXPECT_GT(r.loop.counters().non_finite_inputs, 0u);
  for (const auto& c : r.hal.commands()) {
    for (double v : c.velocity) ASSERT_TRUE(std::isfinite(v));
  }
  EXPECT_TRUE(r.loop.flight_recorder().frozen());
  // After the fault the arm was stopped and disabled; reset brings it back to Ready.
  EXPECT_FALSE(r.hal.enabled());
  r.loop.post_event(EventType::kReset);
  r.tick();
  EXPECT_EQ(r.loop.state(), SafetyState::kReady);
}

TEST(ServoLoop, NaNSetpointIsRejected) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  Setpoint s = r.sp(0.1);
  s.velocity[1] = std::numeric_limits<double>::quiet_NaN();
  r.loop.submit_setpoint(s);
  r.tick(10);
  EXPECT_EQ(r.loop.state(), SafetyState::kReady);
  EXPECT_EQ(r.loop.counters().non_finite_inputs, 1u);
  for (const auto& c : r.hal.commands()) {
    for (double v : c.velocity) ASSERT_TRUE(std::isfinite(v));
  }
}

TEST(ServoLoop, CommandBeyondVelocityAccelerationJerkIsClamped) {
  const double vmax = 1.0, amax = 5.0, jmax = 200.0;
  Rig r(test::make_test_arm(3, true, vmax, amax, jmax));
  r.loop.post_event(EventType::kEnable);
  r.tick();
  const std::size_t first = r.hal.command_count();
  for (int i = 0; i < 2000; ++i) {
    const double target = (i / 400) % 2 == 0 ? 50.0 : -50.0;  // far beyond every limit
    r.loop.submit_setpoint(r.sp(target));
    r.tick();
  }
  const auto cmds = r.hal.commands();
  double v_prev = 0.0, a_prev = 0.0;
  double vpeak = 0.0;
  for (std::size_t k = first; k < cmds.size(); ++k) {
    const double v = cmds[k].velocity[0];
    const double a = (v - v_prev) / 1e-3;
    ASSERT_LE(std::abs(v), vmax + 1e-12);
    ASSERT_LE(std::abs(a), amax + 1e-9);
    ASSERT_LE(std::abs(a - a_prev) / 1e-3, jmax + 1e-6);
    vpeak = std::max(vpeak, std::abs(v));
    v_prev = v;
    a_prev = a;
  }
  EXPECT_NEAR(vpeak, vmax, 1e-9);  // the limit is reached, not just undershot
}

TEST(ServoLoop, PositionsNeverLeaveLimits) {
  const double pos = 0.5;
  Rig r(test::make_test_arm(3, false, 1.0, 5.0, 200.0, pos));
  r.loop.post_event(EventType::kEnable);
  r.tick();
  double qmax = 0.0;
  for (int i = 0; i < 6000; ++i) {
    const double target = (i / 1500) % 2 == 0 ? 1.0 : -1.0;  // pushes into both limits
    r.loop.submit_setpoint(r.sp(target));
    r.tick();
    for (int j = 0; j < 3; ++j) {
      const double q = r.hal.plant().position[static_cast<std::size_t>(j)];
      ASSERT_LE(q, pos) << "cycle " << i;
      ASSERT_GE(q, -pos) << "cycle " << i;
      qmax = std::max(qmax, std::abs(q));
    }
  }
  EXPECT_GT(qmax, pos - 0.05);  // it did go close to the limit
  EXPECT_NE(r.loop.state(), SafetyState::kFault);
}

TEST(ServoLoop, HalFaultCodeFaults) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  r.hal.inject(hal::MockArm::Fault::kFaultCode, -1, 0x42);
  r.tick(5);
  EXPECT_EQ(r.loop.state(), SafetyState::kFault);
  EXPECT_EQ(r.loop.reason(), Reason::kHalFault);
  EXPECT_EQ(r.loop.last_snapshot().hal_fault_code, 0x42u);
}

TEST(ServoLoop, FrozenHalFaultsAfterStaleLimit) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  r.hal.inject(hal::MockArm::Fault::kFreeze);
  r.tick(10);
  EXPECT_NE(r.loop.state(), SafetyState::kFault);  // a few stale samples are tolerated
  r.tick(30);
  EXPECT_EQ(r.loop.state(), SafetyState::kFault);
  EXPECT_EQ(r.loop.reason(), Reason::kHalStale);
}

TEST(ServoLoop, ShutdownStopsThenReportsStopped) {
  Rig r(test::make_test_arm(3, true));
  r.loop.post_event(EventType::kEnable);
  r.tick();
  for (int i = 0; i < 500; ++i) {
    r.loop.submit_setpoint(r.sp(0.9));
    r.tick();
  }
  EXPECT_FALSE(r.loop.stopped());
  r.loop.request_shutdown();
  int n = 0;
  while (!r.loop.stopped() && n < 5000) {
    r.loop.submit_setpoint(r.sp(0.9));  // ignored
    r.tick();
    ++n;
  }
  EXPECT_TRUE(r.loop.stopped());
  EXPECT_EQ(r.loop.reason(), Reason::kShutdown);
  EXPECT_GT(n, 100);  // it decelerated, it did not jump to zero
}

TEST(ServoLoop, DisableWaitsForStop) {
  Rig r(test::make_test_arm(3, true));
  r.loop.post_event(EventType::kEnable);
  r.tick();
  for (int i = 0; i < 500; ++i) {
    r.loop.submit_setpoint(r.sp(0.9));
    r.tick();
  }
  r.loop.post_event(EventType::kDisable);
  r.tick();
  EXPECT_TRUE(r.hal.enabled());
  r.tick(2000);
  EXPECT_EQ(r.loop.state(), SafetyState::kDisabled);
  EXPECT_FALSE(r.hal.enabled());
}

// Every fault is recorded (not only the first per arm), and each dump gets its own name.
TEST(ServoLoop, EveryFaultFreezesTheFlightRecorderAgain) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  for (int n = 1; n <= 2; ++n) {
    r.hal.inject(hal::MockArm::Fault::kNaN, 1);
    r.tick(5);
    ASSERT_EQ(r.loop.state(), SafetyState::kFault);
    EXPECT_TRUE(r.loop.flight_recorder().frozen());
    EXPECT_EQ(r.loop.flight_recorder().freezes(), static_cast<std::uint64_t>(n));
    r.loop.post_event(EventType::kReset);
    r.tick();
    ASSERT_EQ(r.loop.state(), SafetyState::kReady);
    EXPECT_FALSE(r.loop.flight_recorder().frozen());
  }
  const auto a = flight_dump_path("/tmp/x", "arm", 1).string();
  const auto b = flight_dump_path("/tmp/x", "arm", 2).string();
  EXPECT_NE(a, b);
  EXPECT_EQ(a.rfind("/tmp/x-arm-", 0), 0u) << a;
  EXPECT_NE(a.find("-" + std::to_string(::getpid()) + "-1.csv"), std::string::npos) << a;
}

// E-stop needs no queue: with the event queue full (the drop is counted), the sticky request
// still latches in the next cycle.
TEST(ServoLoop, EstopLatchesEvenWhenTheEventQueueIsFull) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  r.loop.submit_setpoint(r.sp(0.5));
  r.tick(50);
  ASSERT_EQ(r.loop.state(), SafetyState::kEnabled);
  std::uint64_t dropped = 0;
  for (int i = 0; i < 100; ++i) {
    if (!r.loop.post_event(EventType::kEnable)) ++dropped;  // no-ops, filling the queue
  }
  ASSERT_GT(dropped, 0u);
  EXPECT_FALSE(r.loop.post_event(EventType::kEstop));  // the old path would lose it
  ++dropped;
  r.loop.request_estop(r.now);
  r.loop.submit_setpoint(r.sp(0.5));
  r.tick();
  EXPECT_TRUE(r.loop.estop_latched());
  EXPECT_TRUE(r.loop.last_snapshot().estop_latched);
  EXPECT_EQ(r.loop.state(), SafetyState::kHold);
  EXPECT_EQ(r.loop.reason(), Reason::kEstop);
  EXPECT_EQ(r.loop.last_snapshot().counters.events_dropped, dropped);
}

// A reset received before an e-stop (by stamp) does not clear it, even in the same cycle.
TEST(ServoLoop, ResetOlderThanTheEstopDoesNotClearIt) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  r.loop.post_event(EventType::kReset, r.now + 1);
  r.loop.request_estop(r.now + 2);
  r.tick();
  EXPECT_TRUE(r.loop.estop_latched());
  r.loop.post_event(EventType::kReset, r.now);
  r.tick();
  EXPECT_FALSE(r.loop.estop_latched());
}

// CancelGoal: the plan for the cancelled goal stops driving at once (Hold, decelerating), and
// later plans for it are void.
TEST(ServoLoop, CancelGoalsVoidsTheirPlans) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  Plan p;
  p.steps = 1;
  p.dt = 0.01;
  p.velocity[0] = {0.3, 0.3, 0.3};
  p.goal_stamp_ns = r.now;
  p.goal_seq = 7;
  for (int i = 0; i < 200; ++i) {
    p.stamp_ns = r.now;
    r.loop.submit_plan(p);
    r.tick();
  }
  ASSERT_EQ(r.loop.state(), SafetyState::kEnabled);
  EXPECT_EQ(r.loop.last_snapshot().plan_goal_seq, 7u);
  r.loop.cancel_goals(r.now);
  for (int i = 0; i < 500; ++i) {
    p.stamp_ns = r.now;
    r.loop.submit_plan(p);  // the planner has not noticed yet
    r.tick();
  }
  EXPECT_EQ(r.loop.state(), SafetyState::kHold);
  EXPECT_TRUE(r.loop.stopped());
  EXPECT_GE(r.loop.counters().plans_void, 499u);
  EXPECT_GT(r.loop.last_snapshot().goal_floor_ns, p.goal_stamp_ns);
}

// hold_all (link loss, a failing comms thread): Hold without the queue; nothing older resumes.
TEST(ServoLoop, HoldAllHoldsAndVoidsOlderJogs) {
  Rig r(test::make_test_arm());
  r.loop.post_event(EventType::kEnable);
  r.tick();
  r.loop.submit_setpoint(r.sp(0.5));
  r.tick(20);
  ASSERT_EQ(r.loop.state(), SafetyState::kEnabled);
  Setpoint old = r.sp(0.5);
  r.loop.hold_all(r.now + 1);
  r.tick();
  EXPECT_EQ(r.loop.state(), SafetyState::kHold);
  EXPECT_EQ(r.loop.reason(), Reason::kUserHold);
  r.loop.post_event(EventType::kReset);
  r.tick();
  old.seq = 99;
  r.loop.submit_setpoint(old);  // stamped before the hold: void
  r.tick(10);
  EXPECT_EQ(r.loop.state(), SafetyState::kReady);
}

}  // namespace
}  // namespace sai::rt
