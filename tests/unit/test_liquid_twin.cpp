// The twin pours (issue 16 §2): the sim backend's held container with RRS-PL liquid. The
// container follows the end effector as the plant moves; nothing leaks while upright; tilting
// pours liquid out (mass conserved, the wrist weighs what the container holds); the backend's
// options are checked; with the liquid thread running, the servo loop publishes the held mass,
// tares it and never allocates, and the twin reports its real-time factor.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <thread>

#include <gtest/gtest.h>

#include "hal/registry.hpp"
#include "rt/ft/ft_pipeline.hpp"
#include "rt/servo/servo_loop.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/robot/robot_model.hpp"
#include "sim/backend/liquid_twin.hpp"
#include "support/alloc_counter.hpp"
#include "support/wait.hpp"

namespace sai::sim {
namespace {

struct Rig {
  Rig()
      : model(*robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml")),
        arm(model.arms[0], SimArmParams{}, [this] { return now; }),
        ft(arm, model.arms[0], *model.ft_sensor, SimFtParams{}, [this] { return now; }) {
    cfg.liquid = *liquid::load_liquid_named(SAI_CONFIG_DIR, "water");
    cfg.container = *liquid::load_container_named(SAI_CONFIG_DIR, "cup");
    cfg.solver.world_half_extent = 1.5;
    cfg.solver.threads = 2;
  }
  void feed() {  // SimArm::read publishes the joint feed
    hal::ArmState s;
    now += 1'000'000;
    arm.read(s);
  }
  robot::RobotModel model;
  std::int64_t now = 1'000'000'000;
  SimArm arm;
  SimFtSensor ft;
  LiquidTwinConfig cfg;
};

int wrist_joint(const robot::ArmModel& arm) {  // the wrist joint whose axis is most horizontal
  kinematics::ChainState fk;
  arm.chain.forward(arm.home, fk);
  int best = 3;
  for (int j = 3; j < arm.chain.dof(); ++j) {
    if (std::abs(fk.axis_world[static_cast<std::size_t>(j)].z()) <
        std::abs(fk.axis_world[static_cast<std::size_t>(best)].z()))
      best = j;
  }
  return best;
}

TEST(LiquidTwin, ContainerFollowsTheArmHoldsUprightAndPoursWhenTilted) {
  Rig r;
  r.cfg.fill_g = 120.0;  // ~960 particles: short on a loaded 2-core machine
  auto twin = LiquidTwin::create(r.cfg, r.model.arms[0], r.arm, *r.model.ft_sensor, r.ft);
  ASSERT_TRUE(twin.has_value()) << twin.error().message;
  auto& t = **twin;
  const double initial = t.truth().source_g;
  EXPECT_NEAR(initial, 120.0, t.particle_g());
  // Upright and still: after 0.3 s nothing has left the cup, and the wrist weighs cup + water.
  for (int k = 0; k < 150; ++k) {
    r.feed();
    t.step_once();
  }
  EXPECT_DOUBLE_EQ(t.truth().source_g, initial);
  hal::WrenchSample w;
  r.now += 20'000'000;
  ASSERT_EQ(r.ft.read(w), hal::HalStatus::kOk);  // takes the latest held load
  Eigen::Vector3d f, tq;
  r.ft.ideal_wrench(r.model.arms[0].home, f, tq);
  // The held load (world) along gravity: cup + liquid (sloshing has settled to within 10 g).
  kinematics::ChainState fk;
  r.model.arms[0].chain.forward(r.model.arms[0].home, fk);
  const Eigen::Matrix3d rs =
      (fk.link[static_cast<std::size_t>(r.model.ft_sensor->link)] * r.model.ft_sensor->pose_in_link)
          .linear();
  SimFtSensor empty(r.arm, r.model.arms[0], *r.model.ft_sensor, SimFtParams{},
                    [&] { return r.now; });
  Eigen::Vector3d f0, t0;
  empty.ideal_wrench(r.model.arms[0].home, f0, t0);
  const double held_g = -(rs * (f - f0)).z() / 9.81 * 1e3;
  EXPECT_NEAR(held_g, initial + 1e3 * r.cfg.container.mass_kg, 10.0);
  // The container pose is the end effector's times the grasp.
  const Eigen::Isometry3d pose = t.container_pose(r.model.arms[0].home);
  EXPECT_LT((pose.linear().col(2) - Eigen::Vector3d::UnitZ()).norm(), 1e-9);  // upright at home
  // Tilt the wrist by 110 deg over 0.8 s and hold 0.3 s: the liquid leaves the cup and mass is
  // conserved.
  const int j = wrist_joint(r.model.arms[0]);
  std::vector<double> q = r.model.arms[0].home;
  const double q0 = q[static_cast<std::size_t>(j)];
  double moved = 0.0;
  for (int k = 0; k < 550; ++k) {
    const double s = std::min(1.0, k / 400.0);
    q[static_cast<std::size_t>(j)] = q0 + s * 110.0 * std::numbers::pi / 180.0;
    r.arm.set_position(q);
    r.feed();
    t.step_once();
    const Eigen::Isometry3d p = t.container_pose(q);
    moved = std::max(moved, std::acos(std::clamp(p.linear().col(2).z(), -1.0, 1.0)));
  }
  const LiquidTruth tr = t.truth();
  std::printf("tilt %.0f deg: source %.1f g, receiver %.1f g, spilled %.1f g\n",
              moved * 180 / std::numbers::pi, tr.source_g, tr.receiver_g, tr.spilled_g);
  EXPECT_GT(moved, 60.0 * std::numbers::pi / 180.0);
  EXPECT_LT(tr.source_g, initial - 30.0);
  EXPECT_NEAR(tr.source_g + tr.receiver_g + tr.spilled_g, initial, 1e-6);
}

TEST(LiquidTwin, BackendOptionsAreChecked) {
  auto model = *robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  hal::ArmBackendConfig c;
  c.robot = &model;
  c.options = {{"liquid", "water"}, {"fill-g", "abc"}, {"config-dir", SAI_CONFIG_DIR}};
  auto b = hal::make_arm("sim", c);
  ASSERT_FALSE(b.has_value());
  EXPECT_NE(b.error().message.find("--fill-g 'abc'"), std::string::npos) << b.error().message;
  c.options = {{"liquid", "water"}, {"fill-g", "4000"}, {"config-dir", SAI_CONFIG_DIR}};
  b = hal::make_arm("sim", c);
  ASSERT_FALSE(b.has_value());
  EXPECT_NE(b.error().message.find("holds only"), std::string::npos) << b.error().message;
  c.options = {{"liquid", "nectar"}, {"config-dir", SAI_CONFIG_DIR}};
  b = hal::make_arm("sim", c);
  ASSERT_FALSE(b.has_value());
  EXPECT_NE(b.error().message.find("nectar"), std::string::npos) << b.error().message;
  c.options = {{"container", "cup"}};
  b = hal::make_arm("sim", c);
  ASSERT_FALSE(b.has_value());
  EXPECT_NE(b.error().message.find("need --liquid"), std::string::npos) << b.error().message;
  c.options = {{"liquid", "water"}, {"colour", "blue"}};
  b = hal::make_arm("sim", c);
  ASSERT_FALSE(b.has_value());
  EXPECT_NE(b.error().message.find("colour"), std::string::npos) << b.error().message;
}

// The whole path at real time: the backend's liquid thread runs beside a 1 kHz servo loop in
// this thread; the servo side only touches triple buffers (no allocation, no lock: the test
// counts allocations), the held mass reaches the arm state, tare zeroes it, and the twin
// publishes its real-time factor.
TEST(LiquidTwin, LiquidThreadBesideTheServoLoop) {
  if (test::under_emulator()) {
    // Under qemu-aarch64 the liquid ran at a real-time factor of 0.01 (0.35 natively on the
    // loaded VM, 0.04 under ASan): its 2 simulated seconds below would take over 3 min of wall
    // time. The twin's physics is covered there by
    // ContainerFollowsTheArmHoldsUprightAndPoursWhenTilted (no clock).
    GTEST_SKIP() << "the liquid thread beside a 1 kHz servo loop needs native compute speed";
  }
  auto model = *robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  hal::ArmBackendConfig c;
  c.robot = &model;
  c.options = {{"liquid", "water"}, {"fill-g", "200"}, {"config-dir", SAI_CONFIG_DIR}};
  auto b = hal::make_arm("sim", c);
  ASSERT_TRUE(b.has_value()) << b.error().message;
  ASSERT_TRUE(b->ft != nullptr);
  ASSERT_TRUE(static_cast<bool>(b->liquid_realtime_factor));
  rt::FtCalibration cal;  // the sim sensor's true payload and biases
  const SimFtParams truth;
  cal.mass_kg = truth.mass_kg;
  cal.com_m = truth.com_m;
  cal.force_bias = truth.force_bias;
  cal.torque_bias = truth.torque_bias;
  auto pl = rt::FtPipeline::create(*model.ft_sensor, cal, 2, 100.0, 1.0);
  ASSERT_TRUE(pl.has_value());
  rt::ServoLoop loop(model.arms[0], rt::ServoOptions{}, *b->arm, b->ft.get(), std::move(*pl));
  loop.post_event(rt::EventType::kEnable, realtime::monotonic_ns());
  ASSERT_TRUE(static_cast<bool>(b->liquid_truth));
  // The liquid runs at its own pace (behind the wall clock on a slow or loaded machine, far
  // behind under a sanitizer): the tare and the end are at simulated times of the liquid, the
  // wall clock only bounds the wait. The water settles within about 1 simulated second.
  constexpr double kTareAtSimS = 1.2, kEndAtSimS = 2.0;
  auto next = std::chrono::steady_clock::now();
  const auto wall_bound = next + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                     std::chrono::duration<double>(test::scaled(120.0)));
  std::uint64_t allocs = 0;
  rt::ServoSnapshot before, after;
  bool tared = false;
  double sim_s = 0.0;
  {
    test::AllocationGuard guard;
    while (sim_s < kEndAtSimS && std::chrono::steady_clock::now() < wall_bound) {
      next += std::chrono::milliseconds(1);
      std::this_thread::sleep_until(next);
      loop.step(realtime::monotonic_ns());
      sim_s = b->liquid_truth().sim_time_s;
      if (!tared && sim_s >= kTareAtSimS) {
        before = loop.last_snapshot();
        loop.request_tare(realtime::monotonic_ns());
        tared = true;
      }
    }
    after = loop.last_snapshot();
    allocs = guard.count();
  }
  const double rtf = b->liquid_realtime_factor();
  std::printf(
      "held before tare %.1f g (truth 200 g water + 120 g cup), after tare %.1f g "
      "(tare %.1f g), liquid real-time factor %.2f, %.2f simulated s\n",
      before.held_mass_g, after.held_mass_g, after.tare_g, rtf, sim_s);
  ASSERT_GE(sim_s, kEndAtSimS) << "the liquid did not reach " << kEndAtSimS
                               << " simulated s within the wait bound (real-time factor " << rtf
                               << ")";
  EXPECT_EQ(allocs, 0u);
  ASSERT_TRUE(before.weight_valid);
  EXPECT_NEAR(before.held_mass_g, 320.0, 25.0);
  EXPECT_NEAR(after.tare_g, before.held_mass_g, 25.0);
  EXPECT_NEAR(after.held_mass_g, 0.0, 15.0);
  EXPECT_GT(rtf, 0.0);
  EXPECT_LE(rtf, 1.1);  // paced: never ahead of real time
}

}  // namespace
}  // namespace sai::sim
