// F/T calibration and compensation on the simulated wrist sensor (Table 3.1 noise, Table 3.2
// payload): the static least squares must recover the paper's gripper from >= 12 poses.
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "rt/ft/ft_calibration.hpp"
#include "rt/ft/ft_calibration_run.hpp"
#include "rt/ft/ft_pipeline.hpp"
#include "shared/robot/robot_model.hpp"
#include "sim/arm/sim_arm.hpp"
#include "sim/arm/sim_ft_sensor.hpp"

namespace sai::rt {
namespace {

struct SimWrist {
  SimWrist()
      : model(*robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml")),
        arm(model.arms[0], sim::SimArmParams{}, [this] { return now; }),
        ft(arm, model.arms[0], *model.ft_sensor, sim::SimFtParams{}, [this] { return now; }) {}
  // Averages `n` sensor samples (100 Hz) at joint position q.
  FtPoseSample sample_at(const hal::JointArray& q, int n) {
    const int dof = model.arms[0].chain.dof();
    arm.set_position(std::span<const double>(q.data(), static_cast<std::size_t>(dof)));
    FtPoseSample s;
    for (int i = 0; i < n; ++i) {
      now += 10'000'000;
      hal::WrenchSample w;
      EXPECT_EQ(ft.read(w), hal::HalStatus::kOk);
      for (int k = 0; k < 3; ++k) {
        s.force[k] += w.force[static_cast<std::size_t>(k)] / n;
        s.torque[k] += w.torque[static_cast<std::size_t>(k)] / n;
      }
    }
    kinematics::ChainState fk;
    model.arms[0].chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(dof)),
                                fk);
    s.r_world_sensor =
        (fk.link[static_cast<std::size_t>(model.ft_sensor->link)] * model.ft_sensor->pose_in_link)
            .linear();
    return s;
  }
  robot::RobotModel model;
  std::int64_t now = 1'000'000'000;
  sim::SimArm arm;
  sim::SimFtSensor ft;
};

TEST(FtCalibration, RecoversPaperGripperFrom14Poses) {
  SimWrist w;
  ASSERT_TRUE(w.model.ft_sensor.has_value());
  const auto poses = calibration_poses(w.model.arms[0], 14);
  ASSERT_GE(poses.size(), 12u);
  std::vector<FtPoseSample> samples;
  for (const auto& q : poses) samples.push_back(w.sample_at(q, 60));  // 0.6 s per pose
  auto cal = calibrate_ft(samples);
  ASSERT_TRUE(cal.has_value()) << cal.error().message;
  EXPECT_NEAR(cal->mass_kg, 1.435, 0.002);      // within 2 g
  EXPECT_NEAR(cal->com_m.x(), -0.0011, 0.001);  // within 1 mm
  EXPECT_NEAR(cal->com_m.y(), 0.0008, 0.001);
  EXPECT_NEAR(cal->com_m.z(), 0.0786, 0.001);
  EXPECT_LT((cal->force_bias - w.ft.params().force_bias).norm(), 0.05);
  EXPECT_LT((cal->torque_bias - w.ft.params().torque_bias).norm(), 0.005);
  EXPECT_EQ(cal->poses, 14);
}

TEST(FtCalibration, CompensatedWrenchAtRestIsWithinSensorNoise) {
  SimWrist w;
  const auto poses = calibration_poses(w.model.arms[0], 14);
  std::vector<FtPoseSample> samples;
  for (const auto& q : poses) samples.push_back(w.sample_at(q, 60));
  auto cal = calibrate_ft(samples);
  ASSERT_TRUE(cal.has_value());
  auto pipeline = FtPipeline::create(*w.model.ft_sensor, *cal, 2, 100.0, 1.0);
  ASSERT_TRUE(pipeline.has_value());
  // A pose not used for calibration.
  hal::JointArray q{};
  const auto& home = w.model.arms[0].home;
  for (std::size_t j = 0; j < home.size(); ++j) q[j] = home[j] + 0.3 * std::sin(1.7 * j + 0.4);
  const int dof = w.model.arms[0].chain.dof();
  w.arm.set_position(std::span<const double>(q.data(), static_cast<std::size_t>(dof)));
  kinematics::ChainState fk;
  w.model.arms[0].chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(dof)),
                                fk);
  double mean_f[3] = {0, 0, 0};
  constexpr int kN = 500;
  for (int i = 0; i < kN; ++i) {
    w.now += 10'000'000;
    hal::WrenchSample s;
    ASSERT_EQ(w.ft.read(s), hal::HalStatus::kOk);
    ASSERT_TRUE(pipeline->process(s, fk));
    for (int k = 0; k < 3; ++k)
      mean_f[k] += pipeline->compensated()[static_cast<std::size_t>(k)] / kN;
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(std::abs(mean_f[k]), 0.15) << "axis " << k;  // mean within the 0.15 N resolution
    EXPECT_LT(std::abs(pipeline->filtered()[static_cast<std::size_t>(k)]), 0.15) << "axis " << k;
  }
  for (int k = 3; k < 6; ++k) {
    EXPECT_LT(std::abs(pipeline->filtered()[static_cast<std::size_t>(k)]), 0.005) << "axis " << k;
  }
  // An external 5 N push along z shows up, filtered, as 5 N.
  w.ft.set_external({0, 0, 5.0}, {0, 0, 0});
  for (int i = 0; i < 500; ++i) {
    w.now += 10'000'000;
    hal::WrenchSample s;
    ASSERT_EQ(w.ft.read(s), hal::HalStatus::kOk);
    pipeline->process(s, fk);
  }
  EXPECT_NEAR(pipeline->filtered()[2], 5.0, 0.15);
}

TEST(FtCalibration, RejectsTooFewOrDegeneratePoses) {
  std::vector<FtPoseSample> two(2);
  auto r = calibrate_ft(two);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("at least 3"), std::string::npos);
  std::vector<FtPoseSample> same(12);  // all with the same orientation
  for (auto& s : same) s.force = {0, 0, -14.0};
  auto d = calibrate_ft(same);
  ASSERT_FALSE(d.has_value());
  EXPECT_NE(d.error().message.find("too similar"), std::string::npos);
}

TEST(FtCalibration, SaveLoadRoundTripAndBadFiles) {
  FtCalibration cal;
  cal.mass_kg = 1.2;
  cal.com_m = {0.001, -0.002, 0.07};
  cal.force_bias = {0.5, 0.25, -1};
  cal.torque_bias = {0.01, 0.02, 0.03};
  cal.poses = 12;
  const auto file = std::filesystem::temp_directory_path() / "sai_ft_cal_test.yaml";
  ASSERT_TRUE(save_ft_calibration(cal, file).has_value());
  auto back = load_ft_calibration(file);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_NEAR(back->mass_kg, 1.2, 1e-9);
  EXPECT_NEAR((back->com_m - cal.com_m).norm(), 0.0, 1e-9);
  EXPECT_EQ(back->poses, 12);

  auto missing = load_ft_calibration("/nonexistent/cal.yaml");
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("/nonexistent/cal.yaml"), std::string::npos);

  const auto bad = std::filesystem::temp_directory_path() / "sai_ft_cal_bad.yaml";
  {
    std::ofstream os(bad);
    os << "mass_kg: .nan\ncom_m: [0, 0, 0]\nforce_bias: [0, 0, 0]\ntorque_bias: [0, 0, 0]\n";
  }
  auto nan = load_ft_calibration(bad);
  ASSERT_FALSE(nan.has_value());
  EXPECT_NE(nan.error().message.find("mass_kg"), std::string::npos);
  {
    std::ofstream os(bad);
    os << "mass_kg: 1.0\ncom_m: [0, 0]\nforce_bias: [0, 0, 0]\ntorque_bias: [0, 0, 0]\n";
  }
  auto short_vec = load_ft_calibration(bad);
  ASSERT_FALSE(short_vec.has_value());
  EXPECT_NE(short_vec.error().message.find("com_m"), std::string::npos);
}

}  // namespace
}  // namespace sai::rt
