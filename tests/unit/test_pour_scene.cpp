// Pouring scene and environment (issue 6 §5): mass conservation in particle counts at every
// instant, no particle inside or through a wall while the cup moves, poured mass ordered by
// viscosity, steeper tilt pours faster, adhesion leaves more residue, determinism, and the
// reset()/step() API. Small particle counts keep this fast; the cup-scale solver settings are
// the defaults (5 mm spacing, 2 ms substep, 4 iterations) - the ones the benchmark uses.
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "sim/pour/pour_env.hpp"
#include "sim/pour/scripted_pour.hpp"
#include "support/workload.hpp"

namespace {

using namespace sai::sim;

liquid::LiquidProfile profile(const std::string& name) {
  auto p = liquid::load_liquid_named(SAI_CONFIG_DIR, name);
  EXPECT_TRUE(p.has_value()) << (p ? "" : p.error().message);
  return p.value_or(liquid::LiquidProfile{});
}

pour::SceneConfig small_scene(double fill_ml, int threads = 1) {
  pour::SceneConfig c;
  auto cup = liquid::load_container_named(SAI_CONFIG_DIR, "cup");
  auto bowl = liquid::load_container_named(SAI_CONFIG_DIR, "bowl");
  EXPECT_TRUE(cup.has_value() && bowl.has_value());
  c.source = *cup;
  c.receiver = *bowl;
  c.fill_ml = fill_ml;
  c.solver.threads = threads;
  return c;
}

TEST(PourScene, MassConservedAndNoParticleInOrThroughAWall) {
  auto cfg = small_scene(120.0);  // 960 particles
  auto scene = pour::PourScene::create(cfg, profile("water"));
  ASSERT_TRUE(scene.has_value()) << scene.error().message;
  auto& s = **scene;
  const int n = s.initial_particles();
  const auto profile_tilt = pour::TiltProfile::ramp(120.0, 1.5, 2.5);  // fast: 80 deg/s
  const auto& shapes =
      std::array<const liquid::ContainerShape*, 2>{&s.source_shape(), &s.receiver_shape()};
  std::vector<int> where(static_cast<std::size_t>(n), 0);  // 1 source, 2 receiver, 0 other
  auto classify = [&](const liquid::Vec3f& p, int id) {
    for (int c = 0; c < 2; ++c) {
      const auto q = s.solver().to_local(c, p);
      if (shapes[static_cast<std::size_t>(c)]->in_cavity(q.x, q.y, q.z)) return c + 1;
      (void)id;
    }
    return 0;
  };
  for (std::size_t i = 0; i < s.solver().size(); ++i)
    where[s.solver().ids()[i]] = classify(s.solver().positions()[i], 0);
  int inside_wall = 0, tunnelled = 0, exits = 0;
  const double dt = cfg.solver.substep_s;
  for (int k = 1; k * dt <= profile_tilt.duration_s + 1e-9; ++k) {
    s.advance(dt, s.pivot(), profile_tilt.angle_at(k * dt));
    const auto m = s.counts();
    ASSERT_EQ(m.source + m.receiver + m.spilled, n);
    const auto& x = s.solver().positions();
    const auto& ids = s.solver().ids();
    for (std::size_t i = 0; i < x.size(); ++i) {
      for (int c = 0; c < 2; ++c) {
        const auto q = s.solver().to_local(c, x[i]);
        float nx, ny, nz;
        if (shapes[static_cast<std::size_t>(c)]->signed_distance(q.x, q.y, q.z, nx, ny, nz) < 0.0f)
          ++inside_wall;
      }
      const int now = classify(x[i], 0);
      const int before = where[ids[i]];
      if (before != 0 && now != before) {
        // Leaving a container is only possible over its rim: the particle must be near the
        // rim height in that container's frame.
        const int c = before - 1;
        const auto q = s.solver().to_local(c, x[i]);
        const double rim = shapes[static_cast<std::size_t>(c)]->spec().depth;
        const double spout = shapes[static_cast<std::size_t>(c)]->spec().spout_depth;
        ++exits;
        if (q.z < rim - spout - 0.006) ++tunnelled;
      }
      where[ids[i]] = now;
    }
  }
  const auto m = s.counts();
  std::printf("final: source %d receiver %d spilled %d of %d; exits %d\n", m.source, m.receiver,
              m.spilled, n, exits);
  EXPECT_EQ(inside_wall, 0);
  EXPECT_EQ(tunnelled, 0);
  EXPECT_GT(exits, n / 2);  // the liquid did pour
  EXPECT_GT(m.receiver, n / 2);
}

std::map<std::string, double> poured_after(const std::vector<std::string>& liquids,
                                           const pour::TiltProfile& tilt, double fill_ml) {
  std::map<std::string, double> out;
  for (const auto& name : liquids) {
    auto scene = pour::PourScene::create(small_scene(fill_ml), profile(name));
    EXPECT_TRUE(scene.has_value());
    const auto r = pour::run_scripted_pour(**scene, tilt);
    out[name] = r.poured_g / r.initial_g;
    std::printf("%-10s poured %.1f%% spilled %.1f%% remaining %.1f%%\n", name.c_str(),
                100 * r.poured_g / r.initial_g, 100 * r.spilled_g / r.initial_g,
                100 * r.remaining_g / r.initial_g);
  }
  return out;
}

TEST(PourScene, PouredMassDecreasesWithViscosity) {
  const auto tilt = pour::TiltProfile::ramp(110.0, 2.0, 3.0);
  // Thinnest to thickest. Under SAI_TEST_REDUCED=1 (the ASan stage, where the four pours took
  // 265 s on the loaded VM) the two ends, water and honey: the same solver code, fewer pours.
  const auto liquids = sai::test::workload<std::vector<std::string>>(
      "PourScene: water and honey of the 4 liquids", {"water", "milk", "dish_soap", "honey"},
      {"water", "honey"});
  const auto f = poured_after(liquids, tilt, 100.0);
  for (std::size_t i = 1; i < liquids.size(); ++i)
    EXPECT_GT(f.at(liquids[i - 1]), f.at(liquids[i])) << liquids[i - 1] << " vs " << liquids[i];
}

TEST(PourScene, SteeperTiltPoursFaster) {
  auto run = [](double deg) {
    auto scene = pour::PourScene::create(small_scene(100.0), profile("water"));
    return pour::run_scripted_pour(**scene, pour::TiltProfile::ramp(deg, 1.5, 2.0)).poured_g;
  };
  const double shallow = run(70.0), steep = run(110.0);
  std::printf("poured after 2 s: 70 deg %.1f g, 110 deg %.1f g\n", shallow, steep);
  EXPECT_GT(steep, shallow + 5.0);
}

TEST(PourScene, AdhesionLeavesMoreResidue) {
  auto run = [](double adhesion, double drag) {
    auto p = profile("dish_soap");
    p.adhesion = adhesion;
    p.wall_drag = drag;
    auto scene = pour::PourScene::create(small_scene(100.0), p);
    return pour::run_scripted_pour(**scene, pour::TiltProfile::ramp(130.0, 1.5, 3.0)).remaining_g;
  };
  const double clean = run(0.0, 0.0), sticky = run(1.5, 0.5);
  std::printf("residue in the source: adhesion 0 -> %.1f g, adhesion 1.5 -> %.1f g\n", clean,
              sticky);
  EXPECT_GT(sticky, clean + 2.0);
}

TEST(PourScene, SameSeedSameMassCurvesAndThreadsIdentical) {
  auto curve = [](int threads, std::uint64_t seed) {
    auto cfg = small_scene(60.0, threads);
    cfg.seed = seed;
    auto scene = pour::PourScene::create(cfg, profile("water"));
    pour::run_scripted_pour(**scene, pour::TiltProfile::ramp(110.0, 1.0, 1.3));
    std::vector<double> v;
    for (const auto& s : (*scene)->history()) {
      v.push_back(s.receiver_g);
      v.push_back(s.source_g);
      v.push_back(s.measured_g);
    }
    return v;
  };
  const auto a = curve(1, 5), b = curve(1, 5), c = curve(2, 5), d = curve(1, 6);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
  EXPECT_NE(a, d);  // another seed: other jitter and sensor noise
}

TEST(PourEnv, ResetAndStepFollowAlgorithms4And5) {
  pour::EnvConfig cfg;
  cfg.scene.solver.rest_distance = 0.006;
  cfg.max_steps = 200;
  cfg.randomization.viscosity = 0.2;
  int hooked = 0;
  cfg.hook = [&hooked](liquid::LiquidProfile&, std::mt19937_64&) { ++hooked; };
  cfg.scene.fill_ml = 120.0;
  pour::PourEnv env(cfg);
  auto cup = liquid::load_container_named(SAI_CONFIG_DIR, "cup");
  auto bowl = liquid::load_container_named(SAI_CONFIG_DIR, "bowl");
  auto obs = env.reset(profile("water"), *cup, *bowl, 60.0, 3);
  ASSERT_TRUE(obs.has_value()) << obs.error().message;
  EXPECT_EQ(hooked, 1);
  EXPECT_EQ(obs->size(), 12u);
  EXPECT_DOUBLE_EQ((*obs)[8], 60.0);
  EXPECT_DOUBLE_EQ((*obs)[5], 0.07);
  EXPECT_DOUBLE_EQ((*obs)[11], 0.0);
  const double x0 = env.scene()->pivot().x();
  pour::StepResult r;
  double total = 0.0;
  int steps = 0;
  bool tilted_before_above = false;
  while (!r.done && steps < 200) {
    const bool above_before = std::abs(env.scene()->pivot().x() - x0) > 0.11;
    r = env.step({1.0, 0.2});
    if (!above_before && env.scene()->tilt() > 0.0 && steps < 5) tilted_before_above = true;
    // While it is carried upright at 0.2 m/s nothing may leave the source (no leak, no tunnel).
    if (env.scene()->tilt() == 0.0 && !r.done) {
      const auto m = env.scene()->counts();
      EXPECT_EQ(m.source, env.scene()->initial_particles()) << "step " << steps;
    }
    total += r.reward;
    ++steps;
  }
  std::printf("episode: %d steps, reward %.3f, measured %.1f g, poured %.1f g, spilled %.1f g\n",
              steps, total, r.info.measured_g, r.info.poured_g, r.info.spilled_g);
  EXPECT_FALSE(tilted_before_above);  // translates first, then tilts
  EXPECT_GT(env.scene()->pivot().x(), x0 + 0.1);
  EXPECT_TRUE(r.done);
  EXPECT_FALSE(r.info.collision);
  EXPECT_GT(r.info.poured_g, 40.0);  // it poured towards the target
  EXPECT_LT(total, 2.0 + 1e-9);
  EXPECT_GT(total, -1.0);  // no collision penalty
  // After done, step() is a no-op that reports done.
  EXPECT_TRUE(env.step({1.0, 0.2}).done);
}

}  // namespace
