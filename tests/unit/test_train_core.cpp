// sim/train without LibTorch (issue 15 §1, §7): the training config's errors, the curriculum's
// lesson fractions, GAE against a hand-computed sequence, the ROM vector environment (lessons
// switch with progress; a saved state replays bit-identically), the calibration fit recovering
// known coefficients, and the evaluation on the ROM.
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "sim/train/calibrate.hpp"
#include "sim/train/evaluate.hpp"
#include "sim/train/gae.hpp"
#include "sim/train/pour_vector_env.hpp"
#include "support/temp_dir.hpp"

namespace {

using namespace sai::sim;
using train::TrainConfig;

std::string base_yaml() {
  std::ifstream in(std::string(SAI_CONFIG_DIR) + "/train/pournet.yaml");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(TrainConfig, ShippedConfigLoads) {
  auto c = TrainConfig::load(std::string(SAI_CONFIG_DIR) + "/train/pournet.yaml");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_EQ(c->curriculum.size(), 3u);
  EXPECT_EQ(c->hidden.size(), 3u);
  EXPECT_TRUE(c->icm.enabled);
}

TEST(TrainConfig, BadFieldsNameFileAndField) {
  auto expect = [](const std::string& yaml, const std::string& field) {
    auto c = TrainConfig::parse(yaml, "t.yaml");
    ASSERT_FALSE(c.has_value()) << field;
    EXPECT_NE(c.error().message.find("t.yaml"), std::string::npos) << c.error().message;
    EXPECT_NE(c.error().message.find(field), std::string::npos) << c.error().message;
  };
  expect("seed: 1\nstepz: 10\n", "stepz");
  expect("envs: 0\n", "envs");
  expect("gamma: 1.5\n", "gamma");
  expect("learning_rate: .nan\n", "learning_rate");
  expect("hidden: [64, 0]\n", "hidden");
  expect("activation: sigmoid\n", "activation");
  expect("icm: {beta: 2}\n", "icm.beta");
  expect("icm: {gamma: 2}\n", "gamma");
  expect("env: {max_steps: 5}\n", "env.max_steps");
  expect("curriculum: [{fraction: 0.5, liquids: [water]}]\n", "sum");
  expect("curriculum: [{fraction: 1, liquids: []}]\n", "non-empty");
  expect("targets_g: [100]\n", "targets_g");
  expect("seed: [1, 2]\n", "seed");
}

TEST(TrainConfig, CurriculumSwitchesAtTheConfiguredFractions) {
  auto c = TrainConfig::parse(base_yaml(), "pournet.yaml");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_EQ(c->lesson_at(0.0), 0);
  EXPECT_EQ(c->lesson_at(0.2499), 0);
  EXPECT_EQ(c->lesson_at(0.25), 1);
  EXPECT_EQ(c->lesson_at(0.4999), 1);
  EXPECT_EQ(c->lesson_at(0.5), 2);
  EXPECT_EQ(c->lesson_at(0.999), 2);
  EXPECT_EQ(c->lesson_at(1.0), 2);
}

TEST(Gae, MatchesAHandComputedSequence) {
  // One env, 4 steps, an episode ending at t = 1; gamma 0.9, lambda 0.8.
  const std::vector<float> r{1.0f, 2.0f, 0.5f, -1.0f};
  const std::vector<float> v{0.5f, 1.0f, 0.2f, 0.3f, 0.4f};
  const std::vector<std::uint8_t> d{0, 1, 0, 0};
  std::vector<float> adv, ret;
  train::compute_gae(4, 1, r, v, d, 0.9, 0.8, adv, ret);
  const double d3 = -1.0 + 0.9 * 0.4 - 0.3;  // -0.94
  const double d2 = 0.5 + 0.9 * 0.3 - 0.2;   // 0.57
  const double d1 = 2.0 - 1.0;               // terminal: 1.0
  const double d0 = 1.0 + 0.9 * 1.0 - 0.5;   // 1.4
  const double a3 = d3, a2 = d2 + 0.72 * a3, a1 = d1, a0 = d0 + 0.72 * a1;
  EXPECT_NEAR(adv[3], a3, 1e-6);
  EXPECT_NEAR(adv[2], a2, 1e-6);
  EXPECT_NEAR(adv[1], a1, 1e-6);
  EXPECT_NEAR(adv[0], a0, 1e-6);
  EXPECT_NEAR(ret[0], a0 + 0.5, 1e-6);
  // Two envs interleaved time-major give the same per-env result.
  std::vector<float> r2, v2;
  std::vector<std::uint8_t> d2v;
  for (int t = 0; t < 4; ++t) {
    r2.push_back(r[static_cast<std::size_t>(t)]), r2.push_back(0.0f);
    d2v.push_back(d[static_cast<std::size_t>(t)]), d2v.push_back(0);
  }
  for (int t = 0; t < 5; ++t) v2.push_back(v[static_cast<std::size_t>(t)]), v2.push_back(0.0f);
  train::compute_gae(4, 2, r2, v2, d2v, 0.9, 0.8, adv, ret);
  EXPECT_NEAR(adv[0], a0, 1e-6);
  EXPECT_NEAR(adv[6], a3, 1e-6);
  EXPECT_NEAR(adv[1], 0.0, 1e-7);
}

pour::RomTable test_table() {
  pour::RomTable t;
  for (const char* n : {"water", "ink", "oil", "glycerine", "honey", "ketchup"}) {
    pour::RomCoefficients k;
    k.discharge = 0.4;
    t.liquids[n] = k;
  }
  return t;
}

TEST(PourVectorEnv, LessonsFollowProgressAndStateReplaysIdentically) {
  auto c = TrainConfig::parse(base_yaml() + "\n", "pournet.yaml");
  ASSERT_TRUE(c.has_value());
  c->envs = 4;
  auto env = train::PourVectorEnv::create(*c, SAI_CONFIG_DIR, test_table(), 0);
  ASSERT_TRUE(env.has_value()) << env.error().message;
  auto& e = **env;
  std::vector<float> a(8, 0.5f);
  train::StepBatch sb;
  std::vector<int> lessons_seen(3, 0);
  for (double progress : {0.0, 0.3, 0.6}) {
    e.set_progress(progress);
    for (int k = 0; k < 400; ++k) {
      e.step(a, sb);
      for (const auto& end : sb.ended) ++lessons_seen[static_cast<std::size_t>(end.lesson)];
    }
    for (int i = 0; i < e.size(); ++i) {
      EXPECT_EQ(e.spec(i).lesson, c->lesson_at(progress)) << "progress " << progress;
    }
  }
  for (int l = 0; l < 3; ++l) EXPECT_GT(lessons_seen[static_cast<std::size_t>(l)], 0) << l;
  // Lesson 1's liquids only: water and ink.
  e.set_progress(0.0);
  for (int k = 0; k < 400; ++k) e.step(a, sb);
  for (int i = 0; i < e.size(); ++i) {
    const std::string name = e.liquids()[static_cast<std::size_t>(e.spec(i).liquid)].name;
    EXPECT_TRUE(name == "water" || name == "ink") << name;
  }
  // Mid-episode state, restored into a fresh env, continues identically.
  for (int k = 0; k < 37; ++k) e.step(a, sb);
  const std::string state = e.save_state();
  auto env2 = train::PourVectorEnv::create(*c, SAI_CONFIG_DIR, test_table(), 0);
  ASSERT_TRUE(env2.has_value());
  ASSERT_TRUE((*env2)->load_state(state).has_value());
  std::vector<float> o1, o2;
  train::StepBatch sb2;
  for (int k = 0; k < 300; ++k) {
    for (std::size_t j = 0; j < a.size(); ++j) a[j] = static_cast<float>(std::sin(0.1 * k + j));
    e.step(a, sb);
    (*env2)->step(a, sb2);
    ASSERT_EQ(sb.rewards, sb2.rewards) << k;
    ASSERT_EQ(sb.terminal_obs, sb2.terminal_obs) << k;
  }
  e.observe(o1);
  (*env2)->observe(o2);
  EXPECT_EQ(o1, o2);
  EXPECT_FALSE((*env2)->load_state("garbage").has_value());
}

// History features (config `features`): appended after the 12-D observation, computed by the
// runtime's PolicyFeatures from the same observations, and restored with the episode's replay.
TEST(PourVectorEnv, HistoryFeaturesFollowTheObservationsAndReplay) {
  auto c = TrainConfig::parse(base_yaml() + "\nfeatures: [weight_rate_gps, tilt_rate_radps]\n",
                              "pournet.yaml");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  c->envs = 2;
  auto env = train::PourVectorEnv::create(*c, SAI_CONFIG_DIR, test_table(), 0);
  ASSERT_TRUE(env.has_value()) << env.error().message;
  auto& e = **env;
  ASSERT_EQ(e.obs_dim(), 14);
  sai::host::pour::PolicyFeatures ref(c->features);
  std::vector<float> o;
  e.observe(o);
  ASSERT_EQ(o.size(), 28u);
  EXPECT_EQ(o[12], 0.0f);
  EXPECT_EQ(o[13], 0.0f);
  std::vector<float> a = {0.6f, 1.0f, 0.6f, 1.0f};
  train::StepBatch sb;
  sai::host::pour::PourObservation h{};
  for (std::size_t k = 0; k < 12; ++k) h[k] = o[k];
  double f[2];
  ref.update(h, c->env.control_period_s, f);
  bool flowing = false;
  for (int k = 0; k < 60; ++k) {
    e.step(a, sb);
    if (!sb.ended.empty() && sb.ended[0].env == 0) break;  // a new episode: features restart
    e.observe(o);
    // Inputs are float32: compare with the double reference at float precision.
    for (std::size_t j = 0; j < 12; ++j) h[j] = static_cast<double>(o[j]);
    ref.update(h, c->env.control_period_s, f);
    EXPECT_NEAR(o[12], f[0], 1e-3 * (1.0 + std::abs(f[0]))) << k;
    EXPECT_NEAR(o[13], f[1], 1e-3 * (1.0 + std::abs(f[1]))) << k;
    flowing = flowing || o[12] > 5.0f;
  }
  EXPECT_TRUE(flowing) << "the measured flow feature sees the pour";
  const std::string state = e.save_state();
  auto env2 = train::PourVectorEnv::create(*c, SAI_CONFIG_DIR, test_table(), 0);
  ASSERT_TRUE(env2.has_value());
  ASSERT_TRUE((*env2)->load_state(state).has_value());
  std::vector<float> o2;
  (*env2)->observe(o2);
  EXPECT_EQ(o, o2);
  auto bad = TrainConfig::parse(base_yaml() + "\nfeatures: [weight_rate_gps, psychic]\n", "x.yaml");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("features[1]"), std::string::npos) << bad.error().message;
}

TEST(PourVectorEnv, MissingRomCoefficientsAreAnError) {
  auto c = TrainConfig::parse(base_yaml(), "pournet.yaml");
  ASSERT_TRUE(c.has_value());
  pour::RomTable t;
  t.liquids["water"] = pour::RomCoefficients{};
  auto env = train::PourVectorEnv::create(*c, SAI_CONFIG_DIR, t, 0);
  ASSERT_FALSE(env.has_value());
  EXPECT_NE(env.error().message.find("'ink'"), std::string::npos) << env.error().message;
}

TEST(Calibration, RecoversCoefficientsFromARomReference) {
  // A trace made by the ROM itself with known coefficients is fitted back to ~0 g RMS.
  pour::SceneConfig sc;
  sc.source = *liquid::load_container_named(SAI_CONFIG_DIR, "cup");
  sc.receiver = *liquid::load_container_named(SAI_CONFIG_DIR, "bowl");
  auto lp = liquid::load_liquid_named(SAI_CONFIG_DIR, "oil");
  ASSERT_TRUE(lp.has_value());
  pour::RomCoefficients truth;
  truth.discharge = 0.3;
  truth.onset_tau_s = 0.2;
  truth.film_fraction = 0.05;
  truth.yield_head_m = 0.002;
  truth.fall_extra_s = 0.1;
  truth.ref_viscosity = lp->flex.viscosity;
  truth.ref_cohesion = lp->flex.cohesion;
  truth.ref_adhesion = lp->flex.adhesion;
  std::vector<pour::TiltProfile> profiles{pour::TiltProfile::ramp(110.0, 3.0, 6.0),
                                          pour::TiltProfile::ramp(75.0, 4.0, 6.0)};
  std::vector<train::PourTrace> traces;
  for (const auto& p : profiles) {
    train::PourTrace t;
    for (double s = 0.01; s <= p.duration_s + 1e-9; s += 0.01) t.t.push_back(s);
    auto g = train::rom_trace(sc, *lp, truth, p, t.t);
    ASSERT_TRUE(g.has_value());
    t.receiver_g = *g;
    t.tilt_rad.assign(t.t.size(), 0.0);
    traces.push_back(t);
  }
  auto fit = train::fit_rom(sc, *lp, traces, profiles, 450);
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_LT(fit->rms_g, 2.0);
  EXPECT_GT(traces[0].receiver_g.back(), 150.0);
}

TEST(Evaluate, BaselinesOnTheRomAndBadArguments) {
  const pour::RomTable t = test_table();
  train::EvalOptions o;
  o.config_dir = SAI_CONFIG_DIR;
  o.rom = &t;
  o.liquids = {"water"};
  o.targets = {100.0};
  o.pours = 3;
  for (const char* c : {"pd", "regulator", "flow", "open_loop"}) {
    o.controller = c;
    auto r = train::evaluate(o);
    ASSERT_TRUE(r.has_value()) << c << ": " << r.error().message;
    ASSERT_EQ(r->rows.size(), 1u);
    EXPECT_EQ(r->pours.size(), 3u);
    EXPECT_LT(r->rows[0].mean_abs_error_g, 100.0) << c;
    EXPECT_GT(r->rows[0].pour_s, 0.0) << c;
  }
  o.controller = "pd";
  o.targets = {-5.0};
  EXPECT_FALSE(train::evaluate(o).has_value());
  o.targets = {100.0};
  o.liquids = {"mercury"};
  auto bad = train::evaluate(o);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("mercury"), std::string::npos) << bad.error().message;
}

// Viscous liquids at the 2.4 rad tilt limit (issue 15, session 24): PD on honey 200 g tilts at full
// speed to the limit and holds it (the scale never nears the target). Past ~2.2 rad the lip is
// behind the bowl's near wall from the pour position, so most of the stream lands outside - in
// RRS-PL too: `sai-train eval --plant rrs --controller pd --liquids honey --targets 200 --pours 1
// --seed 7` spilled 314 g of 375 g (receiver 15 g). The ROM (shipped coefficients) must keep
// spilling like the particle simulation there, within a bound, not "fix" it away.
TEST(Evaluate, RomSpillsLikeRrsPlAtTheTiltLimit) {
  auto t = pour::RomTable::load(std::filesystem::path(SAI_CONFIG_DIR) / "train" / "rom.yaml");
  ASSERT_TRUE(t.has_value()) << t.error().message;
  train::EvalOptions o;
  o.config_dir = SAI_CONFIG_DIR;
  o.rom = &*t;
  o.controller = "pd";
  o.liquids = {"honey"};
  o.targets = {200.0};
  o.pours = 1;
  o.seed = 7;
  o.env.max_steps = 300;
  auto r = train::evaluate(o);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  constexpr double kRrsSpillG = 314.1, kRrsReceiverG = 15.2;
  EXPECT_GT(r->pours[0].spill_g, 0.6 * kRrsSpillG);
  EXPECT_LT(r->pours[0].spill_g, 1.2 * kRrsSpillG);
  EXPECT_LT(r->pours[0].measured_g, kRrsReceiverG + 30.0);
}

}  // namespace
