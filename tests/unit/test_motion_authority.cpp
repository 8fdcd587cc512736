// Motion authority (issue 13 §1, docs/safety.md): nothing moves that nobody currently asks for.
// The servo loop, the planner thread and the limiter on the mock HAL with a virtual clock. These
// tests use only APIs that existed before the fix, so each of them was run against the old code
// too (they failed there; see the commit message).
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "hal/mock/mock_arm.hpp"
#include "rt/plan/planner_thread.hpp"
#include "rt/plan/rmrc_planner.hpp"
#include "rt/servo/servo_loop.hpp"
#include "support/test_arm.hpp"

namespace sai::rt {
namespace {

constexpr std::int64_t kPeriod = 1'000'000;  // 1 kHz servo, virtual time

// Servo loop + RMRC planner thread (stepped at 100 Hz) on the mock HAL.
struct Closed {
  explicit Closed(robot::ArmModel a, ServoOptions o = {})
      : arm(std::move(a)),
        hal(arm.chain.dof(), 400000, [this] { return now; }),
        loop(arm, o, hal),
        rmrc(arm),
        planner(loop, rmrc, {}) {
    hal.set_position(arm.home);
  }
  // One servo cycle (and a planner step every 10th); `jog` streams a setpoint each cycle.
  void cycle(const double* jog = nullptr) {
    now += kPeriod;
    if (jog != nullptr) {
      Setpoint sp;
      for (int j = 0; j < arm.chain.dof(); ++j) sp.velocity[static_cast<std::size_t>(j)] = *jog;
      sp.stamp_ns = now;
      sp.seq = ++seq;
      loop.submit_setpoint(sp);
    }
    if (n++ % 10 == 0) planner.step(now);
    loop.step(now);
  }
  void run(double seconds, const double* jog = nullptr) {
    for (int i = 0; i < static_cast<int>(seconds * 1000); ++i) cycle(jog);
  }
  void enable() {
    loop.post_event(EventType::kEnable);
    cycle();
  }
  // A goal `dp` away from the current end effector, given now.
  void goal(const Eigen::Vector3d& dp) {
    kinematics::ChainState fk;
    arm.chain.forward(std::span<const double>(hal.plant().position.data(),
                                              static_cast<std::size_t>(arm.chain.dof())),
                      fk);
    GoalPose g;
    const Eigen::Vector3d p = fk.ee.translation() + dp;
    const Eigen::Quaterniond q(fk.ee.linear());
    g.position = {p.x(), p.y(), p.z()};
    g.orientation = {q.w(), q.x(), q.y(), q.z()};
    g.stamp_ns = now;
    g.seq = ++seq;
    planner.submit_goal(g);
  }
  double max_abs_command_since(std::size_t from) const {
    double m = 0.0;
    const auto cmds = hal.commands();
    for (std::size_t k = from; k < cmds.size(); ++k) {
      for (double v : cmds[k].velocity) m = std::max(m, std::abs(v));
    }
    return m;
  }
  robot::ArmModel arm;
  std::int64_t now = 1'000'000'000;
  std::uint64_t seq = 0;
  int n = 0;
  hal::MockArm hal;
  ServoLoop loop;
  RmrcPlanner rmrc;
  PlannerThread planner;
};

// Drives toward a goal, applies `interrupt`, waits until stopped, resets: the arm must stay
// still although the planner still has (had) the old goal.
template <typename F>
void expect_reset_does_not_redrive(F interrupt) {
  Closed c(test::make_test_arm(3, true));
  c.enable();
  c.goal({-0.1, 0.1, 0.05});
  c.run(0.15);
  ASSERT_EQ(c.loop.state(), SafetyState::kEnabled);
  ASSERT_GT(c.max_abs_command_since(0), 0.05);  // it was moving toward the goal
  interrupt(c);
  c.run(1.0);
  ASSERT_NE(c.loop.state(), SafetyState::kEnabled);
  ASSERT_TRUE(c.loop.stopped());
  c.loop.post_event(EventType::kReset);
  const std::size_t from = c.hal.command_count();
  c.run(1.0);
  EXPECT_NE(c.loop.state(), SafetyState::kEnabled);
  EXPECT_EQ(c.max_abs_command_since(from), 0.0) << "the old goal was driven again after reset";
  // A new goal, given after the reset, moves it again.
  c.goal({0.0, -0.1, 0.0});
  c.run(0.2);
  EXPECT_EQ(c.loop.state(), SafetyState::kEnabled);
  EXPECT_GT(c.max_abs_command_since(from), 0.01);
}

TEST(MotionAuthority, ResetAfterEstopDoesNotRedriveTheOldGoal) {
  expect_reset_does_not_redrive([](Closed& c) { c.loop.post_event(EventType::kEstop); });
}

TEST(MotionAuthority, ResetAfterHoldDoesNotRedriveTheOldGoal) {
  // Hold is what a lease expiry / release and a host-silence hold send.
  expect_reset_does_not_redrive([](Closed& c) { c.loop.post_event(EventType::kHold); });
}

TEST(MotionAuthority, ResetAfterFaultDoesNotRedriveTheOldGoal) {
  expect_reset_does_not_redrive([](Closed& c) {
    c.hal.inject(hal::MockArm::Fault::kNaN, 1);  // one NaN sample: Fault(non-finite-input)
    c.cycle();
    c.cycle();
    ASSERT_EQ(c.loop.state(), SafetyState::kFault);
  });
}

TEST(MotionAuthority, JogAfterAReachedGoalIsNotInterleavedWithPlans) {
  auto arm = test::make_test_arm(3, true);
  Closed c(arm);
  c.enable();
  c.goal({0.0, 0.0, 0.0});  // where it is: reached at once (3 joints cannot reach every pose)
  c.run(0.5);
  ASSERT_EQ(c.planner.stats().last_status, PlanStatus::kReached);
  ASSERT_EQ(c.loop.state(), SafetyState::kEnabled);  // holding the goal with zero plans
  const double jog = 0.1;
  c.run(0.3, &jog);
  const std::size_t from = c.hal.command_count();
  c.run(0.3, &jog);
  const auto cmds = c.hal.commands();
  for (std::size_t k = from; k < cmds.size(); ++k) {
    ASSERT_NEAR(cmds[k].velocity[0], jog, 1e-9) << "command " << k - from << " of the jog";
  }
}

TEST(MotionAuthority, ResetDoesNotClearTheEstopWhileFaultedAndMoving) {
  Closed c(test::make_test_arm(3, true, 1.0, 2.0, 200.0));
  c.enable();
  const double jog = 0.9;
  c.run(1.0, &jog);
  ASSERT_EQ(c.loop.state(), SafetyState::kEnabled);
  c.hal.inject(hal::MockArm::Fault::kFaultCode, -1, 0x17);
  c.cycle(&jog);
  ASSERT_EQ(c.loop.state(), SafetyState::kFault);
  ASSERT_FALSE(c.loop.stopped());  // braking from 0.9 rad/s at 2 rad/s^2 takes ~0.45 s
  c.loop.post_event(EventType::kEstop);
  c.cycle(&jog);
  ASSERT_TRUE(c.loop.estop_latched());
  c.loop.post_event(EventType::kReset);  // while still braking: refused
  c.cycle(&jog);
  EXPECT_TRUE(c.loop.estop_latched());
  EXPECT_EQ(c.loop.state(), SafetyState::kFault);
}

// Limiter: Hold near a position limit with a low Hold deceleration. The braking envelope must
// use the deceleration in force; the arm stops short of the limit with no velocity step.
TEST(MotionAuthority, HoldNearALimitStopsWithoutAVelocityStep) {
  const double pos = 1.0, acc = 5.0;
  ServoOptions o;
  o.stop_decel_scale = 0.25;
  Closed c(test::make_test_arm(3, false, 1.0, acc, 200.0, pos), o);
  c.enable();
  const double jog = 1.0;
  // Toward +limit until 0.25 rad before the margin: inside the scaled stopping distance
  // (1 / (2 * 1.25) = 0.4 rad), outside the full one (0.1 rad + lag).
  for (int i = 0; i < 5000 && c.hal.plant().position[0] < pos - 0.01 - 0.25; ++i) c.cycle(&jog);
  ASSERT_GT(c.hal.plant().position[0], pos - 0.3);
  c.loop.post_event(EventType::kHold);
  const std::size_t from = c.hal.command_count() - 1;
  c.run(2.0);
  const auto cmds = c.hal.commands();
  for (std::size_t k = from + 1; k < cmds.size(); ++k) {
    const double dv = std::abs(cmds[k].velocity[0] - cmds[k - 1].velocity[0]);
    ASSERT_LE(dv, acc * 1e-3 + 1e-9) << "velocity step at command " << k - from;
  }
  EXPECT_LE(c.hal.plant().position[0], pos);
  EXPECT_TRUE(c.loop.stopped());
  EXPECT_NE(c.loop.state(), SafetyState::kFault);
}

// Limiter: a stop (Hold, e-stop, Fault, staleness) entered while a joint accelerates at acc_max
// never speeds the arm up (docs/safety.md "Braking"). Before the fix the limiter ramped that
// acceleration down at the jerk bound, so the command kept rising for acc_max / jerk_max. From
// the first stop cycle on: |v| non-increasing on every joint, |a| <= acc_max, the acceleration
// changes by at most acc_max per cycle (a stop's jerk bound, acc_max / dt), and by at most
// jerk_max * dt except on that first cycle and on landing at zero.
enum class StopKind { kHold, kEstop, kNaNFault, kStale };

void expect_stop_never_speeds_up(StopKind kind) {
  const double acc = 5.0, jerk = 200.0, dt = 1e-3;
  ServoOptions o;
  o.stop_decel_scale = 0.25;  // the Hold deceleration; a Fault or e-stop brakes likewise
  Closed c(test::make_test_arm(3, true, 2.0, acc, jerk), o);
  c.enable();
  const double jog = 2.0;
  c.run(0.1, &jog);  // still accelerating at acc_max (0..2 rad/s takes 0.4 s)
  ASSERT_NEAR(c.loop.last_snapshot().command_accel[0], acc, 1e-6);
  std::size_t first = 0;  // index of the first command written in the stop
  switch (kind) {
    case StopKind::kHold:
    case StopKind::kEstop:
      c.loop.post_event(kind == StopKind::kHold ? EventType::kHold : EventType::kEstop);
      first = c.hal.command_count();
      c.run(2.0, &jog);  // the operator keeps jogging: ignored
      break;
    case StopKind::kNaNFault:
      c.hal.inject(hal::MockArm::Fault::kNaN, 50, 1);
      first = c.hal.command_count();
      c.run(2.0, &jog);
      break;
    case StopKind::kStale:        // the jog stops; Hold after the staleness timeout (100 ms)
      double accel_before = 0.0;  // in the last Enabled cycle
      for (int i = 0; i < 1000 && c.loop.state() == SafetyState::kEnabled; ++i) {
        first = c.hal.command_count();
        accel_before = c.loop.last_snapshot().command_accel[0];
        c.cycle();
      }
      ASSERT_EQ(c.loop.state(), SafetyState::kHold);
      ASSERT_GT(accel_before, 0.5 * acc) << "not accelerating when the stop began";
      c.run(2.0);
      break;
  }
  ASSERT_NE(c.loop.state(), SafetyState::kEnabled);
  const auto cmds = c.hal.commands();
  ASSERT_GT(cmds.size(), first + 10);
  const int dof = c.arm.chain.dof();
  double v_entry = 0.0;
  for (int j = 0; j < dof; ++j) v_entry = std::max(v_entry, std::abs(cmds[first - 1].velocity[j]));
  ASSERT_GT(v_entry, 0.2);
  for (std::size_t k = first; k < cmds.size(); ++k) {
    for (int j = 0; j < dof; ++j) {
      const double v2 = cmds[k].velocity[j], v1 = cmds[k - 1].velocity[j],
                   v0 = cmds[k - 2].velocity[j];
      ASSERT_LE(std::abs(v2), std::abs(v1) + 1e-12)
          << "joint " << j << " speeds up at stop cycle " << k - first;
      const double a1 = (v2 - v1) / dt, a0 = (v1 - v0) / dt;
      ASSERT_LE(std::abs(a1), acc + 1e-6) << "joint " << j << " cycle " << k - first;
      ASSERT_LE(std::abs(a1 - a0), acc + 1e-6) << "joint " << j << " cycle " << k - first;
      if (k > first && v2 != 0.0 && v1 != 0.0) {
        ASSERT_LE(std::abs(a1 - a0), jerk * dt + 1e-6) << "joint " << j << " cycle " << k - first;
      }
    }
  }
  EXPECT_TRUE(c.loop.stopped());
  for (int j = 0; j < dof; ++j) EXPECT_EQ(cmds.back().velocity[j], 0.0);
}

TEST(MotionAuthority, HoldEnteredAtFullAccelerationNeverSpeedsUp) {
  expect_stop_never_speeds_up(StopKind::kHold);
}
TEST(MotionAuthority, EstopEnteredAtFullAccelerationNeverSpeedsUp) {
  expect_stop_never_speeds_up(StopKind::kEstop);
}
TEST(MotionAuthority, FaultEnteredAtFullAccelerationNeverSpeedsUp) {
  expect_stop_never_speeds_up(StopKind::kNaNFault);
}
TEST(MotionAuthority, StaleHoldEnteredAtFullAccelerationNeverSpeedsUp) {
  expect_stop_never_speeds_up(StopKind::kStale);
}

// Limiter: the last-resort position clamp (the measured position suddenly close to a limit
// while moving toward it fast) never changes the velocity by more than acc_max * dt per cycle.
TEST(MotionAuthority, LastResortClampAtALimitHasNoVelocityStep) {
  const double pos = 0.5, acc = 5.0;
  Closed c(test::make_test_arm(3, false, 1.0, acc, 200.0, pos));
  c.enable();
  const double jog = 1.0;
  c.run(0.25, &jog);  // 1 rad/s reached at q ~ 0.15
  ASSERT_NEAR(c.loop.last_snapshot().command[0], 1.0, 1e-9);
  const double near[3] = {pos - 5e-4, pos - 5e-4, pos - 5e-4};
  c.hal.set_position(near);  // an encoder jump: 0.5 mrad from the limit at 1 rad/s
  const std::size_t from = c.hal.command_count() - 1;
  c.run(0.5, &jog);
  const auto cmds = c.hal.commands();
  for (std::size_t k = from + 1; k < cmds.size(); ++k) {
    const double dv = std::abs(cmds[k].velocity[0] - cmds[k - 1].velocity[0]);
    ASSERT_LE(dv, acc * 1e-3 + 1e-9) << "velocity step at command " << k - from;
    for (double v : cmds[k].velocity) ASSERT_TRUE(std::isfinite(v));
  }
}

}  // namespace
}  // namespace sai::rt
