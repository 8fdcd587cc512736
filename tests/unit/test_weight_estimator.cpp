// Weight at the wrist (issue 16 §1): the held mass beyond the calibrated payload from the
// gravity-compensated wrench and the sensor orientation from FK, on the simulated Jaco2 wrist
// with the paper's gripper and Table 3.1 noise. A known load sequence (empty, a 250 g step, a
// ramp down at 25 g/s to 100 g, a hold) at sensor tilts 0-120 deg; a cup tilting under load;
// tare; non-finite input; allocation-free in the servo loop.
#define EIGEN_RUNTIME_NO_MALLOC
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "rt/ft/ft_pipeline.hpp"
#include "rt/ft/weight_estimator.hpp"
#include "rt/servo/servo_loop.hpp"
#include "shared/robot/robot_model.hpp"
#include "sim/arm/sim_arm.hpp"
#include "sim/arm/sim_ft_sensor.hpp"
#include "support/alloc_counter.hpp"

namespace sai::rt {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::int64_t kSampleNs = 10'000'000;  // 100 Hz

// The simulated wrist, its pipeline calibrated with the sensor's true payload and biases.
struct Wrist {
  Wrist()
      : model(*robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml")),
        arm(model.arms[0], sim::SimArmParams{}, [this] { return now; }),
        ft(arm, model.arms[0], *model.ft_sensor, sim::SimFtParams{}, [this] { return now; }) {
    FtCalibration cal;
    cal.mass_kg = ft.params().mass_kg;
    cal.com_m = ft.params().com_m;
    cal.force_bias = ft.params().force_bias;
    cal.torque_bias = ft.params().torque_bias;
    pipeline.emplace(*FtPipeline::create(*model.ft_sensor, cal, 2, 100.0, 1.0));
    q0 = model.arms[0].home;
  }
  int dof() const { return model.arms[0].chain.dof(); }
  Eigen::Matrix3d sensor_rotation(const std::vector<double>& q) {
    model.arms[0].chain.forward(q, fk);
    return (fk.link[static_cast<std::size_t>(model.ft_sensor->link)] *
            model.ft_sensor->pose_in_link)
        .linear();
  }
  // Joint positions whose sensor orientation is tilted by `tilt` from home's: one wrist joint
  // turned, the one whose axis is most horizontal at home (a tilt about a horizontal axis).
  std::vector<double> tilted(double tilt) {
    std::vector<double> q = q0;
    model.arms[0].chain.forward(q0, fk);
    int best = 0;
    double best_h = 1.0;
    for (int j = 3; j < dof(); ++j) {
      const double h = std::abs(fk.axis_world[static_cast<std::size_t>(j)].z());
      if (h < best_h) best_h = h, best = j;
    }
    const Eigen::Vector3d g0 = sensor_rotation(q0).transpose() * Eigen::Vector3d::UnitZ();
    double best_err = 1e9, best_a = 0.0;
    for (double a = -3.2; a <= 3.2; a += 0.0005) {  // scan: the joint angle giving that tilt
      q = q0;
      q[static_cast<std::size_t>(best)] += a;
      const Eigen::Vector3d g = sensor_rotation(q).transpose() * Eigen::Vector3d::UnitZ();
      const double err = std::abs(std::acos(std::clamp(g.dot(g0), -1.0, 1.0)) - tilt);
      if (err < best_err) best_err = err, best_a = a;
    }
    q = q0;
    q[static_cast<std::size_t>(best)] += best_a;
    return q;
  }
  // One 100 Hz sample at q with `grams` held at `com` (sensor frame).
  const WeightEstimate& sample(const std::vector<double>& q, double grams,
                               const Eigen::Vector3d& com = {0.0, 0.02, 0.12}) {
    arm.set_position(q);
    ft.set_held_load({grams * 1e-3 * ft.params().gravity, com});
    now += kSampleNs;
    hal::WrenchSample w;
    EXPECT_EQ(ft.read(w), hal::HalStatus::kOk);
    model.arms[0].chain.forward(q, fk);
    EXPECT_TRUE(pipeline->process(w, fk));
    return pipeline->weight();
  }
  double tilt_of(const std::vector<double>& q) {
    const Eigen::Vector3d g0 = sensor_rotation(q0).transpose() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d g = sensor_rotation(q).transpose() * Eigen::Vector3d::UnitZ();
    return std::acos(std::clamp(g.dot(g0), -1.0, 1.0));
  }

  robot::RobotModel model;
  std::int64_t now = 1'000'000'000;
  sim::SimArm arm;
  sim::SimFtSensor ft;
  std::optional<FtPipeline> pipeline;
  kinematics::ChainState fk;
  std::vector<double> q0;
};

struct Errors {
  double hold_max_g = 0.0;  // |error| in the holds, 1.5 s after each change
  double hold_rms_g = 0.0;
  double ramp_max_g = 0.0;      // |error| on the ramp (the 1 Hz filter's lag included)
  double flow_ramp_mean = 0.0;  // mean flow on the second half of the ramp (truth -25 g/s)
  double flow_hold_max = 0.0;   // |flow| in the last hold
};

// Load sequence: 0 g for 2 s, 250 g for 3 s, ramp to 100 g at -25 g/s (6 s), 100 g for 3 s.
Errors run_sequence(Wrist& w, const std::vector<double>& q) {
  Errors e;
  double sq = 0.0;
  int nhold = 0, nflow = 0;
  const int n = 1400;
  for (int k = 0; k < n; ++k) {
    const double t = k * 0.01;
    double truth, since_change;
    bool ramp = false;
    if (t < 2.0)
      truth = 0.0, since_change = t + 10.0;
    else if (t < 5.0)
      truth = 250.0, since_change = t - 2.0;
    else if (t < 11.0)
      truth = 250.0 - 25.0 * (t - 5.0), since_change = t - 5.0, ramp = true;
    else
      truth = 100.0, since_change = t - 11.0;
    const WeightEstimate& est = w.sample(q, truth);
    const double err = est.held_g - truth;
    if (ramp && since_change > 1.5) {
      e.ramp_max_g = std::max(e.ramp_max_g, std::abs(err));
      if (since_change > 3.0) e.flow_ramp_mean += est.flow_gps, ++nflow;
    } else if (!ramp && since_change > 1.5) {
      e.hold_max_g = std::max(e.hold_max_g, std::abs(err));
      sq += err * err;
      ++nhold;
      if (t > 12.5) e.flow_hold_max = std::max(e.flow_hold_max, std::abs(est.flow_gps));
    }
  }
  e.hold_rms_g = std::sqrt(sq / std::max(1, nhold));
  e.flow_ramp_mean /= std::max(1, nflow);
  return e;
}

TEST(WeightEstimator, KnownLoadSequenceAtTilts0To120) {
  std::printf("tilt  hold_rms_g  hold_max_g  ramp_max_g  flow_ramp_gps  flow_hold_max_gps\n");
  for (const double tilt_deg : {0.0, 30.0, 60.0, 90.0, 120.0}) {
    Wrist w;
    const auto q = w.tilted(tilt_deg * kDeg);
    EXPECT_NEAR(w.tilt_of(q) / kDeg, tilt_deg, 0.1);
    const Errors e = run_sequence(w, q);
    std::printf("%5.0f  %10.2f  %10.2f  %10.2f  %13.2f  %17.2f\n", tilt_deg, e.hold_rms_g,
                e.hold_max_g, e.ramp_max_g, e.flow_ramp_mean, e.flow_hold_max);
    // Table 3.1: 0.15 N noise per axis = 15 g; the 1 Hz filter leaves ~2 g.
    EXPECT_LT(e.hold_rms_g, 3.0) << "tilt " << tilt_deg;
    EXPECT_LT(e.hold_max_g, 8.0) << "tilt " << tilt_deg;
    // The 2nd-order 1 Hz Butterworth delays a ramp by ~0.22 s: 25 g/s x 0.22 s = 5.6 g.
    EXPECT_LT(e.ramp_max_g, 14.0) << "tilt " << tilt_deg;
    EXPECT_NEAR(e.flow_ramp_mean, -25.0, 3.0) << "tilt " << tilt_deg;
    EXPECT_LT(e.flow_hold_max, 8.0) << "tilt " << tilt_deg;
  }
}

// The cup tilts from upright to 120 deg at 40 deg/s and back with 200 g in it: the estimate is
// projected with the current orientation before the filter, so the tilting is no mass change.
TEST(WeightEstimator, TiltingUnderConstantLoadIsNoMassChange) {
  Wrist w;
  const auto q120 = w.tilted(120.0 * kDeg);
  std::vector<double> q = w.q0;
  for (int k = 0; k < 200; ++k) w.sample(q, 200.0);  // settle upright
  double worst = 0.0;
  const int steps = 300;  // 3 s each way = 40 deg/s
  for (int pass = 0; pass < 2; ++pass) {
    for (int k = 0; k <= steps; ++k) {
      const double s = pass == 0 ? double(k) / steps : 1.0 - double(k) / steps;
      for (std::size_t j = 0; j < q.size(); ++j) q[j] = w.q0[j] + s * (q120[j] - w.q0[j]);
      worst = std::max(worst, std::abs(w.sample(q, 200.0).held_g - 200.0));
    }
  }
  std::printf("200 g tilted 0-120-0 deg at 40 deg/s: max |error| %.2f g\n", worst);
  EXPECT_LT(worst, 8.0);
}

TEST(WeightEstimator, TareZeroesTheHeldMassAndKeepsTracking) {
  Wrist w;
  const auto q = w.tilted(45.0 * kDeg);
  EXPECT_FALSE(w.pipeline->tare());                  // no sample yet
  for (int k = 0; k < 300; ++k) w.sample(q, 120.0);  // an empty cup of 120 g
  ASSERT_TRUE(w.pipeline->tare());
  EXPECT_DOUBLE_EQ(w.pipeline->weight().held_g, 0.0);
  EXPECT_NEAR(w.pipeline->weight().tare_g, 120.0, 5.0);
  double last = 0.0;
  for (int k = 0; k < 300; ++k) last = w.sample(q, 120.0 + 250.0).held_g;  // filled with 250 g
  EXPECT_NEAR(last, 250.0, 6.0);
}

TEST(WeightEstimator, NonFiniteInputKeepsTheEstimateAndBadOptionsAreErrors) {
  auto est = WeightEstimator::create({});
  ASSERT_TRUE(est.has_value());
  const Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  ASSERT_TRUE(est->process({0.0, 0.0, -0.981}, r));  // 100 g below a sensor that is upright
  EXPECT_NEAR(est->estimate().held_g, 100.0, 1e-9);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(est->process({nan, 0.0, -1.0}, r));
  Eigen::Matrix3d bad = r;
  bad(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(est->process({0.0, 0.0, -1.0}, bad));
  EXPECT_NEAR(est->estimate().held_g, 100.0, 1e-9);
  WeightEstimatorOptions o;
  o.cutoff_hz = 80.0;  // above Nyquist at 100 Hz
  auto e1 = WeightEstimator::create(o);
  ASSERT_FALSE(e1.has_value());
  EXPECT_NE(e1.error().message.find("mass filter"), std::string::npos) << e1.error().message;
  o = {};
  o.gravity_world = Eigen::Vector3d::Zero();
  EXPECT_FALSE(WeightEstimator::create(o).has_value());
  o = {};
  o.flow_order = 0;
  auto e2 = WeightEstimator::create(o);
  ASSERT_FALSE(e2.has_value());
  EXPECT_NE(e2.error().message.find("flow filter"), std::string::npos) << e2.error().message;
}

// In the servo loop: the snapshot carries held mass, tare and flow; a tare request is served in
// the servo thread; no allocation in any cycle.
TEST(WeightEstimator, ServoLoopPublishesAndTaresWithoutAllocating) {
  auto model = *robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  std::int64_t now = 1'000'000'000;
  sim::SimArm arm(model.arms[0], sim::SimArmParams{}, [&] { return now; });
  arm.set_position(model.arms[0].home);
  sim::SimFtSensor ft(arm, model.arms[0], *model.ft_sensor, sim::SimFtParams{},
                      [&] { return now; });
  FtCalibration cal;
  cal.mass_kg = ft.params().mass_kg;
  cal.com_m = ft.params().com_m;
  cal.force_bias = ft.params().force_bias;
  cal.torque_bias = ft.params().torque_bias;
  auto pl = FtPipeline::create(*model.ft_sensor, cal, 2, 100.0, 1.0);
  ASSERT_TRUE(pl.has_value());
  ServoLoop loop(model.arms[0], ServoOptions{}, arm, &ft, std::move(*pl));
  ft.set_held_load({0.3 * ft.params().gravity, {0.0, 0.0, 0.1}});
  loop.post_event(EventType::kEnable, now);
  std::uint64_t allocs = 0;
  ServoSnapshot before_tare, after_tare, refilled;
  {
    test::AllocationGuard guard;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int i = 0; i < 6000; ++i) {
      now += 1'000'000;
      if (i == 3000) {
        before_tare = loop.last_snapshot();
        loop.request_tare(now);
      }
      if (i == 3100) after_tare = loop.last_snapshot();
      if (i == 3200) ft.set_held_load({0.5 * ft.params().gravity, {0.0, 0.0, 0.1}});
      loop.step(now);
    }
    refilled = loop.last_snapshot();
    Eigen::internal::set_is_malloc_allowed(true);
    allocs = guard.count();
  }
  EXPECT_EQ(allocs, 0u);
  ASSERT_TRUE(before_tare.weight_valid);
  EXPECT_NEAR(before_tare.held_mass_g, 300.0, 6.0);
  EXPECT_NEAR(after_tare.tare_g, 300.0, 6.0);
  EXPECT_NEAR(after_tare.held_mass_g, 0.0, 6.0);
  EXPECT_NEAR(refilled.held_mass_g, 200.0, 6.0);
  EXPECT_NEAR(refilled.flow_gps, 0.0, 12.0);
}

}  // namespace
}  // namespace sai::rt
