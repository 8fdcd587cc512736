// Fault injection (sai-rt --inject, docs/safety.md "Fault campaign"): the spec parser's errors,
// each HAL fault kind of FaultInjectingArm on a mock arm with a virtual clock, the planner
// decorator, allocation-free read/write, and the servo loop's reaction to a frozen encoder
// (readings stuck, stamps advancing) -- which before the encoder-frozen check let the arm run on.
#define EIGEN_RUNTIME_NO_MALLOC
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "hal/fault/fault_injecting_arm.hpp"
#include "hal/mock/mock_arm.hpp"
#include "rt/plan/fault_injecting_planner.hpp"
#include "rt/servo/servo_loop.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_arm.hpp"

namespace sai::hal::fault {
namespace {

constexpr std::int64_t kPeriod = 1'000'000;

TEST(FaultSpec, ParsesKindTimeDurationArm) {
  auto s = parse_fault_spec("read_error@0.5+0.25:right");
  ASSERT_TRUE(s.has_value()) << s.error().message;
  EXPECT_EQ(s->kind, FaultKind::kReadError);
  EXPECT_DOUBLE_EQ(s->at_s, 0.5);
  EXPECT_DOUBLE_EQ(s->duration_s, 0.25);
  EXPECT_EQ(s->arm, "right");
  auto p = parse_fault_spec("planner_fail@1");
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->kind, FaultKind::kPlannerFail);
  EXPECT_LT(p->duration_s, 0.0);
  EXPECT_TRUE(p->arm.empty());
  EXPECT_FALSE(p->hal());
  const auto w = to_window(*s);
  EXPECT_EQ(w.start_ns, 500'000'000);
  EXPECT_EQ(w.end_ns, 750'000'000);
}

TEST(FaultSpec, BadSpecsSayWhatWasWrong) {
  struct Case {
    const char* spec;
    const char* says;
  };
  for (const auto& c :
       {Case{"read_error", "no '@'"}, Case{"melt@1", "unknown fault kind 'melt'"},
        Case{"nan_sensor@x", "start time 'x'"}, Case{"nan_sensor@-1", "start time '-1'"},
        Case{"nan_sensor@1+0", "duration '0'"}, Case{"nan_sensor@1+nan", "duration 'nan'"},
        Case{"nan_sensor@1:", "empty arm name"}}) {
    auto r = parse_fault_spec(c.spec);
    ASSERT_FALSE(r.has_value()) << c.spec;
    EXPECT_NE(r.error().message.find(c.says), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("frozen_encoder"), std::string::npos) << r.error().message;
  }
}

struct Rig {
  explicit Rig(const std::string& spec) {
    auto s = parse_fault_spec(spec);
    EXPECT_TRUE(s.has_value());
    auto m = std::make_unique<hal::MockArm>(3, 10000, [this] { return now; });
    mock = m.get();
    arm = std::make_unique<FaultInjectingArm>(std::move(m), std::vector<FaultSpec>{*s}, trigger,
                                              [this] { return now; });
    arm->enable();
  }
  hal::JointVelocityCommand cmd(double v) const {
    hal::JointVelocityCommand c;
    c.dof = 3;
    c.velocity[0] = v;
    return c;
  }
  std::int64_t now = 1'000'000'000;
  FaultTrigger trigger;
  hal::MockArm* mock = nullptr;
  std::unique_ptr<FaultInjectingArm> arm;
  hal::ArmState st;
};

TEST(FaultInjectingArm, TimesCountFromTheFirstMotion) {
  Rig r("read_error@0.1+0.05");
  // Standing still for a long time: no trigger, no fault.
  for (int i = 0; i < 1000; ++i) {
    r.now += kPeriod;
    EXPECT_EQ(r.arm->read(r.st), hal::HalStatus::kOk);
    EXPECT_EQ(r.arm->write(r.cmd(0.0)), hal::HalStatus::kOk);
  }
  EXPECT_EQ(r.trigger.t0(), 0);
  EXPECT_EQ(r.arm->write(r.cmd(0.1)), hal::HalStatus::kOk);
  const std::int64_t t0 = r.trigger.t0();
  EXPECT_EQ(t0, r.now);
  int errors = 0;
  for (int i = 0; i < 300; ++i) {
    r.now += kPeriod;
    const auto st = r.arm->read(r.st);
    const std::int64_t t = r.now - t0;
    if (t >= 100'000'000 && t < 150'000'000) {
      EXPECT_EQ(st, hal::HalStatus::kIoError) << t;
      ++errors;
    } else {
      EXPECT_EQ(st, hal::HalStatus::kOk) << t;
    }
  }
  EXPECT_EQ(errors, 50);
}

TEST(FaultInjectingArm, FrozenEncoderRepeatsTheLastReadingWithNewStamps) {
  Rig r("frozen_encoder@0.01");
  r.arm->write(r.cmd(0.5));
  hal::ArmState last;
  for (int i = 0; i < 9; ++i) {
    r.now += kPeriod;
    r.arm->read(last);
  }
  for (int i = 0; i < 100; ++i) {
    r.now += kPeriod;
    ASSERT_EQ(r.arm->read(r.st), hal::HalStatus::kOk);
    EXPECT_EQ(r.st.stamp_ns, r.now);
    EXPECT_EQ(r.st.position[0], last.position[0]);
    EXPECT_EQ(r.st.velocity[0], last.velocity[0]);
  }
  // Underneath, the arm went on moving.
  EXPECT_NEAR(r.mock->plant().position[0], 0.5 * 0.109, 1e-3);
}

TEST(FaultInjectingArm, NanSensorAndDroppedWrites) {
  Rig r("nan_sensor@0+0.01");
  r.arm->write(r.cmd(0.5));
  r.now += kPeriod;
  r.arm->read(r.st);
  EXPECT_TRUE(std::isnan(r.st.position[0]));
  EXPECT_TRUE(std::isnan(r.st.velocity[0]));
  r.now += 20 * kPeriod;
  r.arm->read(r.st);
  EXPECT_TRUE(std::isfinite(r.st.position[0]));

  Rig w("write_dropped@0+0.01");
  EXPECT_EQ(w.arm->write(w.cmd(0.5)), hal::HalStatus::kTimeout);  // the trigger itself: dropped
  const auto n = w.mock->command_count();
  EXPECT_EQ(w.arm->write(w.cmd(0.4)), hal::HalStatus::kTimeout);
  EXPECT_EQ(w.mock->command_count(), n);
  w.now += 20 * kPeriod;
  EXPECT_EQ(w.arm->write(w.cmd(0.3)), hal::HalStatus::kOk);
  EXPECT_EQ(w.mock->command_count(), n + 1);
}

TEST(FaultInjectingArm, ReadAndWriteDoNotAllocate) {
  Rig r("frozen_encoder@0.05+0.05");
  std::uint64_t allocs = 0;
  {
    test::AllocationGuard guard;
    for (int i = 0; i < 20000; ++i) {
      r.now += kPeriod;
      r.arm->read(r.st);
      r.arm->write(r.cmd(0.01 * (i % 7)));
    }
    allocs = guard.count();
  }
  EXPECT_EQ(allocs, 0u);
}

class ConstPlanner : public rt::Planner {
 public:
  rt::PlanStatus plan(const rt::PlannerInput&, rt::Plan& out) noexcept override {
    out.steps = 1;
    out.dt = 0.01;
    ++calls;
    return rt::PlanStatus::kOk;
  }
  const char* name() const noexcept override { return "const"; }
  int calls = 0;
};

TEST(FaultInjectingPlanner, FailsInsideItsWindowOnly) {
  std::int64_t t0 = 0;
  auto inner = std::make_unique<ConstPlanner>();
  auto* in_ptr = inner.get();
  rt::FaultInjectingPlanner p(std::move(inner), {{100'000'000, 200'000'000}}, [&] { return t0; });
  rt::PlannerInput in;
  rt::Plan out;
  in.now_ns = 5'000'000'000;
  EXPECT_EQ(p.plan(in, out), rt::PlanStatus::kOk);  // no motion yet: no window
  t0 = 5'000'000'000;
  in.now_ns = t0 + 150'000'000;
  EXPECT_EQ(p.plan(in, out), rt::PlanStatus::kFailed);
  EXPECT_EQ(in_ptr->calls, 1);
  in.now_ns = t0 + 200'000'000;
  EXPECT_EQ(p.plan(in, out), rt::PlanStatus::kOk);
  EXPECT_EQ(p.injected(), 1u);
  EXPECT_STREQ(p.name(), "const");
}

// The servo loop against a frozen encoder: the reading stops changing while the stamps go on.
// Before the encoder-frozen check nothing noticed, and the arm kept the commanded velocity.
TEST(ServoFrozenEncoder, FaultsAndStopsTheTrueArm) {
  robot::ArmModel model = test::make_test_arm(3, true);
  std::int64_t now = 1'000'000'000;
  FaultTrigger trigger;
  auto spec = parse_fault_spec("frozen_encoder@0.2");
  ASSERT_TRUE(spec.has_value());
  auto m = std::make_unique<hal::MockArm>(3, 0, [&] { return now; });
  auto* mock = m.get();
  FaultInjectingArm arm(std::move(m), {*spec}, trigger, [&] { return now; });
  rt::ServoLoop loop(model, rt::ServoOptions{}, arm);
  loop.post_event(rt::EventType::kEnable);
  rt::Setpoint sp;
  std::uint64_t seq = 0;
  double q_at_freeze = 0.0;
  for (int i = 0; i < 3000; ++i) {
    now += kPeriod;
    sp.velocity.fill(0.5);
    sp.stamp_ns = now;
    sp.seq = ++seq;
    loop.submit_setpoint(sp);  // the operator goes on asking for motion
    loop.step(now);
    if (trigger.t0() != 0 && now - trigger.t0() == 200'000'000)
      q_at_freeze = mock->plant().position[0];
  }
  EXPECT_EQ(loop.state(), rt::SafetyState::kFault);
  EXPECT_EQ(loop.reason(), rt::Reason::kEncoderFrozen);
  // 0.01 rad of blind travel to detect, then the stop ramp (0.5 rad/s at 5 rad/s^2): ~0.035 rad.
  // Without the check the true arm runs 1.4 rad further in these 2.8 s.
  EXPECT_LT(mock->plant().position[0] - q_at_freeze, 0.06);
  EXPECT_FALSE(mock->enabled());  // stopped, then the HAL disabled
}

TEST(ServoFrozenEncoder, StillArmAndSlowMotionDoNotTrip) {
  robot::ArmModel model = test::make_test_arm(3, true);
  std::int64_t now = 1'000'000'000;
  hal::MockArm mock(3, 0, [&] { return now; });
  rt::ServoLoop loop(model, rt::ServoOptions{}, mock);
  loop.post_event(rt::EventType::kEnable);
  rt::Setpoint sp;
  for (int i = 0; i < 5000; ++i) {
    now += kPeriod;
    sp.velocity.fill(i < 2500 ? 0.0 : 1e-4);  // standing, then creeping
    sp.stamp_ns = now;
    sp.seq = static_cast<std::uint64_t>(i + 1);
    loop.submit_setpoint(sp);
    loop.step(now);
  }
  EXPECT_EQ(loop.state(), rt::SafetyState::kEnabled) << rt::to_string(loop.reason());
}

}  // namespace
}  // namespace sai::hal::fault
