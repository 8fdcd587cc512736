// The digital twin's arm plant and wrist sensor: lag, saturation, limit reflex, quantisation,
// determinism; the mock HAL's fault injection and command record.
#include <cmath>

#include <gtest/gtest.h>

#include "hal/mock/mock_arm.hpp"
#include "sim/arm/sim_arm.hpp"
#include "sim/arm/sim_ft_sensor.hpp"
#include "support/test_arm.hpp"

namespace sai {
namespace {

hal::JointVelocityCommand cmd(double v, int dof = 3) {
  hal::JointVelocityCommand c;
  c.dof = dof;
  for (int j = 0; j < dof; ++j) c.velocity[static_cast<std::size_t>(j)] = v;
  return c;
}

TEST(SimArm, FirstOrderLagReachesCommandedVelocity) {
  auto model = test::make_test_arm(3, true, 2.0);
  std::int64_t now = 1'000'000'000;
  sim::SimArmParams p;
  p.actuator_tau_s = 0.02;
  sim::SimArm arm(model, p, [&] { return now; });
  hal::ArmState s;
  EXPECT_EQ(arm.write(cmd(1.0)), hal::HalStatus::kDisabled);
  ASSERT_EQ(arm.enable(), hal::HalStatus::kOk);
  arm.read(s);
  ASSERT_EQ(arm.write(cmd(1.0)), hal::HalStatus::kOk);
  now += 20'000'000;  // one time constant
  arm.read(s);
  EXPECT_NEAR(arm.true_velocity()[0], 1.0 - std::exp(-1.0), 0.01);
  now += 200'000'000;
  arm.read(s);
  EXPECT_NEAR(arm.true_velocity()[0], 1.0, 1e-3);
  EXPECT_NEAR(s.velocity[0], 1.0, 0.01);  // measured, with noise
}

TEST(SimArm, SaturatesAtVelocityLimit) {
  auto model = test::make_test_arm(3, true, 0.5);
  std::int64_t now = 1'000'000'000;
  sim::SimArm arm(model, {}, [&] { return now; });
  arm.enable();
  hal::ArmState s;
  arm.read(s);
  arm.write(cmd(3.0));
  now += 500'000'000;
  arm.read(s);
  EXPECT_NEAR(arm.true_velocity()[0], 0.5, 1e-12);
}

TEST(SimArm, DrivingPastALimitLatchesAFaultUntilDisableEnable) {
  auto model = test::make_test_arm(3, false, 1.0, 5.0, 200.0, 0.2);
  std::int64_t now = 1'000'000'000;
  sim::SimArm arm(model, {}, [&] { return now; });
  arm.enable();
  hal::ArmState s;
  arm.read(s);
  arm.write(cmd(1.0));
  now += 1'000'000'000;
  EXPECT_EQ(arm.read(s), hal::HalStatus::kFault);
  EXPECT_EQ(s.state, hal::DeviceState::kFault);
  EXPECT_EQ(s.fault_code, sim::kFaultJointLimit + 0);
  EXPECT_LE(arm.true_position()[0], 0.2);
  EXPECT_EQ(arm.write(cmd(-1.0)), hal::HalStatus::kFault);
  arm.disable();
  EXPECT_EQ(arm.enable(), hal::HalStatus::kOk);
  EXPECT_EQ(arm.read(s), hal::HalStatus::kOk);
}

TEST(SimArm, QuantisedAndDeterministicForASeed) {
  auto model = test::make_test_arm(3, true);
  std::int64_t now = 1'000'000'000;
  sim::SimArmParams p;
  p.seed = 7;
  sim::SimArm a(model, p, [&] { return now; });
  sim::SimArm b(model, p, [&] { return now; });
  a.enable();
  b.enable();
  const double quantum = 2.0 * M_PI / p.encoder_counts_per_rev;
  for (int i = 0; i < 100; ++i) {
    now += 1'000'000;
    hal::ArmState sa, sb;
    a.write(cmd(0.3));
    b.write(cmd(0.3));
    a.read(sa);
    b.read(sb);
    for (int j = 0; j < 3; ++j) {
      const auto k = static_cast<std::size_t>(j);
      ASSERT_EQ(sa.position[k], sb.position[k]);
      const double counts = sa.position[k] / quantum;
      ASSERT_NEAR(counts, std::round(counts), 1e-6);
    }
  }
}

TEST(SimFtSensor, SamplesAtItsRateAndReportsGravityOfPayload) {
  auto model = test::make_test_arm(3, true);
  std::int64_t now = 1'000'000'000;
  sim::SimArm arm(model, {}, [&] { return now; });
  robot::FtSensorModel mount;
  mount.link = 3;
  sim::SimFtParams p;
  p.force_noise_std = {0, 0, 0};
  p.torque_noise_std = {0, 0, 0};
  sim::SimFtSensor ft(arm, model, mount, p, [&] { return now; });
  hal::WrenchSample w;
  EXPECT_EQ(ft.read(w), hal::HalStatus::kOk);
  now += 3'000'000;
  EXPECT_EQ(ft.read(w), hal::HalStatus::kStale);  // 100 Hz: next sample in 10 ms
  now += 7'000'000;
  EXPECT_EQ(ft.read(w), hal::HalStatus::kOk);
  const Eigen::Vector3d f(w.force[0], w.force[1], w.force[2]);
  EXPECT_NEAR((f - p.force_bias).norm(), p.mass_kg * 9.81, 1e-9);
}

TEST(MockArm, InjectedFaultsAndCommandRecord) {
  std::int64_t now = 1'000'000'000;
  hal::MockArm m(3, 10, [&] { return now; });
  hal::ArmState s;
  EXPECT_EQ(m.write(cmd(1.0)), hal::HalStatus::kDisabled);
  m.enable();
  EXPECT_EQ(m.read(s), hal::HalStatus::kOk);
  m.write(cmd(1.0));
  now += 100'000'000;
  m.read(s);
  EXPECT_NEAR(s.position[0], 0.1, 1e-12);  // ideal integration
  m.inject(hal::MockArm::Fault::kFreeze, 2);
  const auto stamp = s.stamp_ns;
  now += 1'000'000;
  m.read(s);
  EXPECT_EQ(s.stamp_ns, stamp);
  m.read(s);
  now += 1'000'000;
  m.read(s);
  EXPECT_GT(s.stamp_ns, stamp);  // fault expired after 2 reads
  m.inject(hal::MockArm::Fault::kNaN, 1, 2);
  m.read(s);
  EXPECT_TRUE(std::isnan(s.position[2]));
  m.inject(hal::MockArm::Fault::kIoError, 1);
  EXPECT_EQ(m.read(s), hal::HalStatus::kIoError);
  m.inject(hal::MockArm::Fault::kDropWrites);
  const auto n = m.command_count();
  m.write(cmd(0.5));
  EXPECT_EQ(m.command_count(), n);
  m.clear_fault();
  for (int i = 0; i < 20; ++i) m.write(cmd(0.5));
  EXPECT_EQ(m.commands().size(), 10u);  // capacity
  // Scripted states come back in order.
  hal::ArmState a, b;
  a.position[0] = 0.7;
  b.position[0] = 0.8;
  m.set_script({a, b});
  m.read(s);
  EXPECT_EQ(s.position[0], 0.7);
  m.read(s);
  EXPECT_EQ(s.position[0], 0.8);
}

}  // namespace
}  // namespace sai
