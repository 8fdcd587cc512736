// The reduced-order pouring model (issue 15 §2, sim/pour/rom.hpp): exact mass conservation,
// more tilt never pours less, geometry (capacity falls with tilt), allocation-free advance(),
// the coefficient table's errors, PourEnv on the ROM (the same observation/handler/reward) and
// the open-loop flag of the action handler.
#include <cmath>
#include <fstream>
#include <tuple>

#include <gtest/gtest.h>

#include "sim/pour/pour_env.hpp"
#include "sim/pour/rom.hpp"
#include "support/alloc_counter.hpp"
#include "support/temp_dir.hpp"

namespace {

using namespace sai::sim;

liquid::LiquidProfile profile(const std::string& name) {
  auto p = liquid::load_liquid_named(SAI_CONFIG_DIR, name);
  EXPECT_TRUE(p.has_value()) << (p ? "" : p.error().message);
  return p.value_or(liquid::LiquidProfile{});
}

pour::SceneConfig scene(const std::string& source = "cup") {
  pour::SceneConfig c;
  c.source = *liquid::load_container_named(SAI_CONFIG_DIR, source);
  c.receiver = *liquid::load_container_named(SAI_CONFIG_DIR, "bowl");
  return c;
}

pour::RomCoefficients water_like() {
  pour::RomCoefficients k;
  k.discharge = 0.5;
  k.onset_tau_s = 0.05;
  k.film_fraction = 0.02;
  k.fall_extra_s = 0.05;
  return k;
}

TEST(Rom, ConservesMassAtEverySubstep) {
  for (const char* src : {"cup", "mug", "bottle", "beaker", "jug"}) {
    auto p = pour::RomPlant::create(scene(src), profile("water"), water_like());
    ASSERT_TRUE(p.has_value()) << src << ": " << p.error().message;
    auto& rom = **p;
    const double m0 = rom.initial_g();
    EXPECT_NEAR(m0, 250.0, 1e-9);
    for (int k = 0; k < 800; ++k) {
      const double tilt = std::min(2.2, 0.01 * k);
      rom.advance(0.01, rom.pivot() + Eigen::Vector3d(k < 400 ? 0.0 : 1e-4, 0, 0), tilt);
      const auto m = rom.masses();
      ASSERT_NEAR(m.source_g + m.receiver_g + m.spilled_g, m0, 1e-9 * m0) << src << " step " << k;
      ASSERT_GE(m.source_g, -1e-12);
    }
    EXPECT_GT(rom.masses().receiver_g, 100.0) << src << ": a 126 deg pour empties most of it";
  }
}

TEST(Rom, CapacityFallsWithTiltAndMoreTiltNeverPoursLess) {
  auto p = pour::RomPlant::create(scene(), profile("water"), water_like());
  ASSERT_TRUE(p.has_value());
  double prev = 1e9;
  for (double th = 0.0; th <= 3.1; th += 0.05) {
    const double c = (*p)->capacity_m3(th);
    EXPECT_LE(c, prev + 1e-15) << th;
    prev = c;
  }
  EXPECT_NEAR((*p)->capacity_m3(0.0) * 1e6, M_PI * 0.035 * 0.035 * 0.086 * 1e6, 10.0)
      << "upright: the cavity below the spout notch";
  double last = -1.0;
  for (double tilt : {0.3, 0.6, 0.9, 1.2, 1.5, 1.8, 2.1}) {
    auto r = pour::RomPlant::create(scene(), profile("honey"), water_like());
    ASSERT_TRUE(r.has_value());
    (*r)->advance(0.3, (*r)->pivot(), tilt);
    (*r)->advance(4.0, (*r)->pivot(), tilt);
    const double out = 250.0 * 1.5 - (*r)->masses().source_g;
    EXPECT_GE(out, last - 1e-9) << "tilt " << tilt;
    last = out;
  }
  EXPECT_GT(last, 200.0);
}

TEST(Rom, ViscousLiquidsPourSlower) {
  auto k = water_like();
  auto fast = pour::RomPlant::create(scene(), profile("water"), k);
  k.discharge = 0.05;
  k.onset_tau_s = 0.5;
  auto slow = pour::RomPlant::create(scene(), profile("water"), k);
  ASSERT_TRUE(fast && slow);
  for (auto* r : {fast->get(), slow->get()}) r->advance(1.5, r->pivot(), 1.6);
  EXPECT_GT((*fast)->masses().receiver_g + (*fast)->masses().spilled_g,
            (*slow)->masses().receiver_g + (*slow)->masses().spilled_g + 10.0);
}

TEST(Rom, AdvanceDoesNotAllocate) {
  auto p = pour::RomPlant::create(scene(), profile("oil"), water_like());
  ASSERT_TRUE(p.has_value());
  auto& rom = **p;
  rom.advance(0.05, rom.pivot(), 0.1);
  sai::test::AllocationGuard g;
  for (int k = 0; k < 200; ++k) {
    rom.advance(0.05, rom.pivot(), 0.01 * k);
    (void)rom.containers_collide();
    (void)rom.masses();
  }
  EXPECT_EQ(g.count(), 0u);
}

TEST(Rom, RejectsBadCoefficientsAndOverfull) {
  auto k = water_like();
  k.discharge = std::nan("");
  auto p = pour::RomPlant::create(scene(), profile("water"), k);
  ASSERT_FALSE(p.has_value());
  EXPECT_NE(p.error().message.find("discharge"), std::string::npos) << p.error().message;
  auto sc = scene();
  sc.fill_ml = 2000.0;
  auto q = pour::RomPlant::create(sc, profile("water"), water_like());
  ASSERT_FALSE(q.has_value());
  EXPECT_NE(q.error().message.find("does not fit"), std::string::npos) << q.error().message;
}

class RomTableTest : public sai::test::TempDirTest {
 protected:
  RomTableTest() : TempDirTest("romtable") {}
  std::filesystem::path write(const std::string& text) {
    std::filesystem::create_directories(dir_);
    const auto f = dir_ / "rom.yaml";
    std::ofstream(f) << text;
    return f;
  }
};

TEST_F(RomTableTest, RoundTripsAndNamesFileAndField) {
  pour::RomTable t;
  t.liquids["water"] = water_like();
  t.rms_g["water"] = 1.25;
  std::filesystem::create_directories(dir_);
  ASSERT_TRUE(t.save(dir_ / "rom.yaml").has_value());
  auto back = pour::RomTable::load(dir_ / "rom.yaml");
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_DOUBLE_EQ(back->liquids.at("water").discharge, 0.5);
  EXPECT_DOUBLE_EQ(back->rms_g.at("water"), 1.25);

  const std::string row =
      "liquids:\n  water: {discharge: 0.5, yield_head_m: 0, onset_tau_s: 0.05, film_fraction: 0,"
      " fall_extra_s: 0, ref_viscosity: 0.01, ref_cohesion: 0.001, ref_adhesion: 0.0001";
  auto bad = pour::RomTable::load(write(row + ", typo: 1}\n"));
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("typo"), std::string::npos) << bad.error().message;
  auto range = pour::RomTable::load(write(
      "liquids:\n  water: {discharge: 9, yield_head_m: 0, onset_tau_s: 0.05, film_fraction: 0,"
      " fall_extra_s: 0, ref_viscosity: 0.01, ref_cohesion: 0.001, ref_adhesion: 0.0001}\n"));
  ASSERT_FALSE(range.has_value());
  EXPECT_NE(range.error().message.find("liquids.water: discharge"), std::string::npos)
      << range.error().message;
  EXPECT_NE(range.error().message.find("rom.yaml"), std::string::npos);
  auto missing = pour::RomTable::load(write("liquids:\n  water: {discharge: 0.5}\n"));
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("yield_head_m"), std::string::npos)
      << missing.error().message;
}

TEST(Rom, UnknownLiquidIsAnError) {
  pour::RomTable t;
  t.liquids["water"] = water_like();
  auto f = pour::rom_plant(t);
  auto p = f(scene(), profile("honey"));
  ASSERT_FALSE(p.has_value());
  EXPECT_NE(p.error().message.find("'honey'"), std::string::npos) << p.error().message;
}

// The same PourEnv (observation, Algorithm 4 handler, Algorithm 5 reward) on the ROM.
TEST(Rom, PourEnvOnTheRomReachesTheTargetWithTheStopRule) {
  pour::RomTable t;
  t.liquids["water"] = water_like();
  pour::EnvConfig ec;
  ec.plant = pour::rom_plant(t);
  pour::PourEnv env(ec);
  auto sc = scene();
  auto o = env.reset(profile("water"), sc.source, sc.receiver, 100.0, 7);
  ASSERT_TRUE(o.has_value()) << o.error().message;
  EXPECT_EQ(env.scene(), nullptr);
  ASSERT_NE(env.plant(), nullptr);
  EXPECT_DOUBLE_EQ((*o)[8], 100.0);
  EXPECT_NEAR((*o)[5], 0.07, 1e-12);
  pour::StepResult r;
  int steps = 0;
  double reward = 0.0;
  do {
    r = env.step({0.4, 0.2});
    reward += r.reward;
    ++steps;
  } while (!r.done && steps < 1000);
  ASSERT_TRUE(r.done);
  EXPECT_LT(steps, ec.max_steps) << "the stop rule ends the episode upright";
  EXPECT_GT(r.info.measured_g, 95.0) << "the stop rule fires at target - tolerance";
  EXPECT_NEAR(r.info.error_g, std::abs(r.info.measured_g - 100.0), 1e-9);
  EXPECT_NEAR(r.info.poured_g + r.info.spilled_g + r.info.remaining_g, 250.0, 1e-6);
  EXPECT_FALSE(r.info.collision);
}

TEST(Rom, WithoutTheStopRuleTheControllerDecides) {
  pour::RomTable t;
  t.liquids["water"] = water_like();
  pour::EnvConfig ec;
  ec.plant = pour::rom_plant(t);
  ec.stop_rule = false;
  pour::PourEnv env(ec);
  auto sc = scene();
  ASSERT_TRUE(env.reset(profile("water"), sc.source, sc.receiver, 50.0, 3).has_value());
  pour::StepResult r;
  int k = 0;
  // Keep tilting past the target: nothing tilts it back automatically.
  for (; k < 120 && !r.done; ++k) r = env.step({0.6, 0.2});
  EXPECT_FALSE(r.done);
  EXPECT_GT(r.info.measured_g, 80.0);
  for (; k < 400 && !r.done; ++k) r = env.step({-1.5, 0.2});
  EXPECT_TRUE(r.done) << "upright again after pouring ends the episode";
}

// The pour's result is what lands in the receiver: the episode's final weight is read after the
// source is upright, the liquid still falling has landed and the 1 Hz sensor filter has caught
// up (EnvConfig::settle_s), not while the scale still lags - e.g. when the step cap ends an
// episode mid-pour.
TEST(Rom, TheFinalWeightIsReadOnceTheLiquidHasSettled) {
  pour::RomTable t;
  t.liquids["water"] = water_like();
  auto run = [&](double settle_s) {
    pour::EnvConfig ec;
    ec.plant = pour::rom_plant(t);
    ec.settle_s = settle_s;
    ec.max_steps = 70;              // ends while pouring
    ec.scene.sensor_noise_n = 0.0;  // the filter's lag alone
    pour::PourEnv env(ec);
    auto sc = scene();
    EXPECT_TRUE(env.reset(profile("water"), sc.source, sc.receiver, 200.0, 5).has_value());
    pour::StepResult r;
    for (int k = 0; k < 1000 && !r.done; ++k) r = env.step({0.6, 0.2});
    EXPECT_TRUE(r.done);
    const pour::PlantMasses m = env.plant()->masses();
    return std::tuple{r, m, env.plant()->tilt()};
  };
  const auto [lagging, m0, tilt0] = run(0.0);
  const auto [settled, m1, tilt1] = run(1.5);
  EXPECT_GT(tilt0, 0.5) << "the step cap ended the episode mid-pour";
  // Read at once, the filtered scale is far below what is (or will be) in the receiver.
  EXPECT_GT(m0.receiver_g + m0.in_flight_g - lagging.info.measured_g, 10.0);
  EXPECT_GT(m0.in_flight_g, 1.0);
  EXPECT_NEAR(lagging.info.spilled_g, m0.spilled_g, 1e-9) << "spill counted the stream";
  // Settled: upright, nothing in flight, the scale shows the receiver's content.
  EXPECT_EQ(tilt1, 0.0);
  EXPECT_NEAR(m1.in_flight_g, 0.0, 1e-9);
  EXPECT_NEAR(settled.info.measured_g, m1.receiver_g, 0.5);
  EXPECT_NEAR(settled.info.error_g, std::abs(settled.info.measured_g - 200.0), 1e-9);
  EXPECT_NEAR(settled.info.spilled_g, m1.spilled_g - m1.in_flight_g, 1e-9);
}
}  // namespace
