// HSMM: EM monotonicity, save/load round trip and validation, online recognition (issue 5 §5).
#include "host/skill/hsmm.hpp"
#include "host/skill/hsmm_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include <Eigen/LU>

#include "host/skill/demo_io.hpp"
#include "host/skill/recognizer.hpp"
#include "host/skill/skill_config.hpp"
#include "support/alloc_counter.hpp"
#include "support/data.hpp"
#include "support/workload.hpp"

namespace sai::host::skill {
namespace {

// Noisy demonstrations of a parametric 2-D curve, 120 samples at 10 ms.
std::vector<Trajectory> synthetic_demos(int shape, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::uniform_real_distribution<double> speed(0.9, 1.1);
  std::vector<Trajectory> out;
  for (int n = 0; n < count; ++n) {
    const int t_len = 120;
    Trajectory tr(t_len, 2);
    const double sp = speed(rng);
    for (int t = 0; t < t_len; ++t) {
      const double s = std::min(1.0, sp * t / (t_len - 1.0));
      double x = 0, y = 0;
      switch (shape) {
        case 0:
          x = 8 * std::cos(2 * std::numbers::pi * s);
          y = 8 * std::sin(2 * std::numbers::pi * s);
          break;
        case 1:
          x = -8 + 16 * s;
          y = 0;
          break;
        case 2:
          x = 8 * std::sin(2 * std::numbers::pi * s);
          y = 8 - 16 * s;
          break;
        default:
          x = 0;
          y = -8 + 16 * s;
          break;
      }
      tr(t, 0) = x + noise(rng);
      tr(t, 1) = y + noise(rng);
    }
    out.push_back(tr);
  }
  return out;
}

// The letters2d CSVs; a missing file fails the test (support/data.hpp's policy).
std::filesystem::path data_dir() { return sai::test::letters_dir(); }

// EM's objective never decreases (up to rounding, 1e-7 relative) over the report's iterations.
void expect_monotone(const HsmmTrainReport& rep, const std::string& what) {
  for (size_t i = 1; i < rep.objective.size(); ++i) {
    EXPECT_GE(rep.objective[i], rep.objective[i - 1] - 1e-7 * std::abs(rep.objective[i - 1]))
        << what << " iteration " << i;
  }
}

TEST(Hsmm, EmNeverDecreasesTheObjective) {
  for (int shape = 0; shape < 4; ++shape) {
    HsmmTrainOptions opt;
    opt.states = 6;
    opt.max_iterations = 40;
    opt.tolerance = 0.0;  // run every iteration
    HsmmTrainReport rep;
    auto m = train_hsmm("s", synthetic_demos(shape, 6, 10 + shape), 0.01, opt, &rep);
    ASSERT_TRUE(m.has_value()) << m.error().message;
    ASSERT_GE(rep.objective.size(), 2u);
    expect_monotone(rep, "shape " + std::to_string(shape));
  }
}

TEST(Hsmm, EmNeverDecreasesOnRealLetters) {
  SAI_REQUIRE_DATA(data_dir() / "S.csv");
  auto demos = load_demos_csv(data_dir() / "S.csv");
  ASSERT_TRUE(demos.has_value()) << demos.error().message;
  HsmmTrainOptions opt;
  opt.max_iterations = 30;
  opt.tolerance = 0.0;
  HsmmTrainReport rep;
  auto m = train_hsmm("S", *demos, 0.01, opt, &rep);
  ASSERT_TRUE(m.has_value()) << m.error().message;
  expect_monotone(rep, "letter data");
}

TEST(Hsmm, EmNeverDecreasesWithTheShrinkagePrior) {
  // The data-scaled covariance prior (shrinkage_count pseudo-samples) is a conjugate prior:
  // MAP-EM stays monotone in the penalised objective.
  for (int shape = 0; shape < 4; ++shape) {
    HsmmTrainOptions opt;
    opt.states = 8;
    opt.max_iterations = 40;
    opt.tolerance = 0.0;
    opt.shrinkage_count = 40.0;
    opt.shrinkage_scale = 0.05;
    HsmmTrainReport rep;
    auto m = train_hsmm("s", synthetic_demos(shape, 6, 20 + shape), 0.01, opt, &rep);
    ASSERT_TRUE(m.has_value()) << m.error().message;
    ASSERT_GE(rep.objective.size(), 2u);
    expect_monotone(rep, "shape " + std::to_string(shape));
  }
  SAI_REQUIRE_DATA(data_dir() / "B.csv");
  auto demos = load_demos_csv(data_dir() / "B.csv");
  ASSERT_TRUE(demos.has_value()) << demos.error().message;
  HsmmTrainOptions opt;
  opt.states = 15;
  // 30 EM iterations on the whole letter; 8 under SAI_TEST_REDUCED=1 (the ASan stage, where this
  // case took 28 s): the same E and M steps, monotonicity checked on each of them.
  opt.max_iterations = test::workload("Hsmm: 8 of the 30 EM iterations on letter B", 30, 8);
  opt.tolerance = 0.0;
  opt.shrinkage_count = 20.0;
  opt.shrinkage_scale = 0.02;
  HsmmTrainReport rep;
  auto m = train_hsmm("B", *demos, 0.01, opt, &rep);
  ASSERT_TRUE(m.has_value()) << m.error().message;
  expect_monotone(rep, "letter data");
  // The prior widens the covariances: each is at least the prior's share n0 Sigma0 / (N_k + n0).
  HsmmTrainOptions plain = opt;
  plain.shrinkage_count = 0.0;
  auto p = train_hsmm("B", *demos, 0.01, plain);
  ASSERT_TRUE(p.has_value());
  double det_prior = 0.0, det_plain = 0.0;
  for (int i = 0; i < m->states(); ++i) {
    det_prior += std::log(m->covariances[i].determinant());
    det_plain += std::log(p->covariances[i].determinant());
  }
  EXPECT_GT(det_prior, det_plain);
  EXPECT_FALSE(train_hsmm("B", *demos, 0.01,
                          [] {
                            HsmmTrainOptions o;
                            o.shrinkage_scale = 0.0;
                            return o;
                          }())
                   .has_value());
}

TEST(Hsmm, StudentTEmissionTendsToTheGaussian) {
  auto m = train_hsmm("circle", synthetic_demos(0, 5, 3), 0.01, {});
  ASSERT_TRUE(m.has_value());
  HsmmModel t = *m;
  t.emission_dof = 1e7;
  StateGaussians g(*m), gt(t);
  Eigen::VectorXd a, b;
  const Eigen::VectorXd x = m->means[1] + Eigen::VectorXd::Constant(4, 0.3);
  g.log_densities(x, a);
  gt.log_densities(x, b);
  EXPECT_TRUE(a.isApprox(b, 1e-4)) << a.transpose() << " vs " << b.transpose();
  // Heavy tails: far from a state the Student-t (nu = 3) costs much less than the Gaussian.
  t.emission_dof = 3.0;
  StateGaussians g3(t);
  const Eigen::VectorXd far = m->means[1] + Eigen::VectorXd::Constant(4, 50.0);
  g.log_densities(far, a);
  g3.log_densities(far, b);
  EXPECT_GT(b(1), a(1) + 10.0);
}

TEST(Hsmm, ConfigReadsTheCovariancePriorAndEmission) {
  auto def = load_skill_config(default_skill_config_path());
  ASSERT_TRUE(def.has_value()) << def.error().message;
  const auto file = std::filesystem::temp_directory_path() / "sai_test_hsmm_config.yaml";
  {
    std::ofstream os(file);
    os << "hsmm:\n  shrinkage_count: 12\n  shrinkage_scale: 0.25\n  emission_dof: 7\n";
  }
  auto c = load_skill_config(file);
  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_EQ(c->hsmm.shrinkage_count, 12.0);
  EXPECT_EQ(c->hsmm.shrinkage_scale, 0.25);
  EXPECT_EQ(c->hsmm.emission_dof, 7.0);
  {
    std::ofstream os(file);
    os << "hsmm:\n  shrinkage_scale: 0\n";
  }
  auto bad = load_skill_config(file);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("shrinkage_scale"), std::string::npos) << bad.error().message;
  std::filesystem::remove(file);
}

TEST(Hsmm, SaveLoadRoundTrip) {
  auto m = train_hsmm("circle", synthetic_demos(0, 5, 3), 0.01, {});
  ASSERT_TRUE(m.has_value());
  const auto file = std::filesystem::temp_directory_path() / "sai_test_hsmm_roundtrip.hsmm.yaml";
  ASSERT_TRUE(save_hsmm(*m, file).has_value());
  auto l = load_hsmm(file);
  ASSERT_TRUE(l.has_value()) << l.error().message;
  EXPECT_EQ(l->name, "circle");
  EXPECT_EQ(l->states(), m->states());
  EXPECT_TRUE(l->transitions.isApprox(m->transitions, 1e-14));
  for (int i = 0; i < m->states(); ++i) {
    EXPECT_TRUE(l->means[i].isApprox(m->means[i], 1e-14));
    EXPECT_TRUE(l->covariances[i].isApprox(m->covariances[i], 1e-14));
  }
  EXPECT_TRUE(l->duration_means.isApprox(m->duration_means, 1e-14));
  EXPECT_EQ(l->emission_dof, 0.0);
  // The training demonstrations are kept relative to their first sample, to 10 digits.
  ASSERT_EQ(m->templates.size(), 5u);
  ASSERT_EQ(l->templates.size(), 5u);
  const auto demos = synthetic_demos(0, 5, 3);
  for (size_t n = 0; n < demos.size(); ++n) {
    EXPECT_TRUE(m->templates[n].isApprox(demos[n].rowwise() - demos[n].row(0), 1e-15));
    EXPECT_EQ(l->templates[n].rows(), demos[n].rows());
    EXPECT_LT((l->templates[n] - m->templates[n]).cwiseAbs().maxCoeff(), 1e-8);
  }
  m->emission_dof = 4.5;
  ASSERT_TRUE(save_hsmm(*m, file).has_value());
  l = load_hsmm(file);
  ASSERT_TRUE(l.has_value()) << l.error().message;
  EXPECT_EQ(l->emission_dof, 4.5);
  std::filesystem::remove(file);
}

TEST(Hsmm, CorruptModelFileIsAClearError) {
  auto m = train_hsmm("circle", synthetic_demos(0, 5, 3), 0.01, {});
  ASSERT_TRUE(m.has_value());
  const auto file = std::filesystem::temp_directory_path() / "sai_test_hsmm_corrupt.hsmm.yaml";
  ASSERT_TRUE(save_hsmm(*m, file).has_value());
  std::string text;
  {
    std::ifstream is(file);
    text.assign(std::istreambuf_iterator<char>(is), {});
  }
  auto write = [&](const std::string& t) { std::ofstream(file) << t; };
  // Truncated file.
  write(text.substr(0, text.size() / 2));
  auto r1 = load_hsmm(file);
  ASSERT_FALSE(r1.has_value());
  EXPECT_NE(r1.error().message.find(file.string()), std::string::npos) << r1.error().message;
  // A non-positive-definite covariance.
  {
    auto bad = *m;
    bad.covariances[1](0, 0) = -1.0;
    std::string t = text;
    auto pos = t.find("covariances:");
    ASSERT_NE(pos, std::string::npos);
    auto line = t.find("  - [", pos);
    t.replace(line + 5, t.find(',', line) - line - 5, "-1");
    write(t);
    auto r2 = load_hsmm(file);
    ASSERT_FALSE(r2.has_value());
    EXPECT_NE(r2.error().message.find("covariances[0]"), std::string::npos) << r2.error().message;
  }
  // A template whose number count is not a multiple of position_dim, and one with a NaN.
  {
    std::string t = text;
    auto pos = t.find("templates:");
    ASSERT_NE(pos, std::string::npos);
    auto line = t.find("  - [", pos);
    t.erase(line + 5, t.find(", ", line) + 2 - (line + 5));  // drop the first number
    write(t);
    auto r4 = load_hsmm(file);
    ASSERT_FALSE(r4.has_value());
    EXPECT_NE(r4.error().message.find("templates"), std::string::npos) << r4.error().message;
    t = text;
    t.replace(t.find("  - [", pos) + 5, 1, ".nan");  // the first point is exactly 0
    write(t);
    auto r5 = load_hsmm(file);
    ASSERT_FALSE(r5.has_value());
    EXPECT_NE(r5.error().message.find("templates"), std::string::npos) << r5.error().message;
  }
  // Garbage and a missing file.
  write("format: [\n");
  EXPECT_FALSE(load_hsmm(file).has_value());
  write("format: sai-hsmm-0\n");
  auto r3 = load_hsmm(file);
  ASSERT_FALSE(r3.has_value());
  EXPECT_NE(r3.error().message.find("format"), std::string::npos);
  std::filesystem::remove(file);
  EXPECT_FALSE(load_hsmm(file).has_value());
}

TEST(Hsmm, DegenerateTrainingInputsAreErrors) {
  EXPECT_FALSE(train_hsmm("x", {}, 0.01, {}).has_value());
  EXPECT_FALSE(train_hsmm("x", {Trajectory(3, 2)}, 0.01, {}).has_value());  // too short
  Trajectory nan_demo = synthetic_demos(1, 1, 1).front();
  nan_demo(10, 1) = std::nan("");
  EXPECT_FALSE(train_hsmm("x", {nan_demo}, 0.01, {}).has_value());
  // Identical points: the covariance prior keeps the model valid (no NaN).
  Trajectory still = Trajectory::Constant(50, 2, 1.5);
  auto m = train_hsmm("still", {still, still}, 0.01, {});
  ASSERT_TRUE(m.has_value()) << m.error().message;
  EXPECT_TRUE(m->validate().has_value());
}

TEST(Recognizer, PicksTheRightSyntheticSkill) {
  std::vector<HsmmModel> models;
  for (int s = 0; s < 4; ++s) {
    auto m = train_hsmm("shape" + std::to_string(s), synthetic_demos(s, 6, 100 + s), 0.01, {});
    ASSERT_TRUE(m.has_value());
    models.push_back(*m);
  }
  auto rec = SkillRecognizer::create(models);
  ASSERT_TRUE(rec.has_value());
  for (int s = 0; s < 4; ++s) {
    const Trajectory test = synthetic_demos(s, 1, 999 + s).front();
    rec->reset();
    for (int t = 0; t < test.rows(); ++t)
      ASSERT_TRUE(rec->update(test.row(t).transpose()).has_value());
    EXPECT_EQ(rec->recognised(), s);
    EXPECT_NEAR(rec->posteriors().sum(), 1.0, 1e-9);
    EXPECT_TRUE(std::isfinite(rec->log_likelihood(s)));
  }
  // A NaN sample is rejected and leaves the state unchanged.
  const double before = rec->log_likelihood(0);
  EXPECT_FALSE(rec->update(Eigen::Vector2d(std::nan(""), 0.0)).has_value());
  EXPECT_EQ(rec->log_likelihood(0), before);
  EXPECT_FALSE(SkillRecognizer::create({}).has_value());
}

TEST(Recognizer, UpdateAllocatesNothingAndTheStudentTVariantWorks) {
  std::vector<HsmmModel> models;
  for (int s = 0; s < 4; ++s) {
    HsmmTrainOptions o;
    o.states = 12;
    o.shrinkage_count = 20.0;
    o.shrinkage_scale = 0.01;
    o.emission_dof = 5.0;
    auto m = train_hsmm("shape" + std::to_string(s), synthetic_demos(s, 6, 300 + s), 0.01, o);
    ASSERT_TRUE(m.has_value()) << m.error().message;
    EXPECT_EQ(m->emission_dof, 5.0);
    models.push_back(*m);
  }
  auto rec = SkillRecognizer::create(models);
  ASSERT_TRUE(rec.has_value());
  for (int s = 0; s < 4; ++s) {
    const Trajectory test = synthetic_demos(s, 1, 777 + s).front();
    rec->reset();
    std::uint64_t allocations = 0;
    for (int t = 0; t < test.rows(); ++t) {
      const Eigen::VectorXd p = test.row(t).transpose();
      bool ok = false;
      {
        sai::test::AllocationGuard guard;
        ok = rec->update(p).has_value();
        allocations += guard.count();
      }
      ASSERT_TRUE(ok);
    }
    EXPECT_EQ(allocations, 0u);
    EXPECT_EQ(rec->recognised(), s);
    EXPECT_GT(rec->progress(s), 0.8);
  }
}

// Independent DTW: the full (t+1) x L cost matrix of [p - p_0, tau v] with the band |i - j| <= W
// around the diagonal (clamped to the template's end), predecessors discounted by gamma, ending
// at (t, min(t, L - 1)).
double brute_force_dtw(const Trajectory& op, int t, const Trajectory& tmpl, int band, double tau,
                       double dt, double gamma) {
  auto feature = [&](const Trajectory& x, int i) {
    Eigen::Vector4d f;
    f.head(2) = (x.row(i) - x.row(0)).transpose();
    f.tail(2) = i == 0 ? Eigen::Vector2d::Zero()
                       : Eigen::Vector2d(tau * (x.row(i) - x.row(i - 1)).transpose() / dt);
    return f;
  };
  const int len = static_cast<int>(tmpl.rows());
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd d = Eigen::MatrixXd::Constant(t + 1, len, inf);
  for (int i = 0; i <= t; ++i) {
    const int c = std::min(i, len - 1);
    for (int j = std::max(0, c - band); j <= std::min(len - 1, c + band); ++j) {
      double from = i == 0 && j == 0 ? 0.0 : inf;
      if (j > 0) from = std::min(from, d(i, j - 1));
      if (i > 0) from = std::min(from, d(i - 1, j));
      if (i > 0 && j > 0) from = std::min(from, d(i - 1, j - 1));
      d(i, j) =
          from == inf ? inf : (feature(op, i) - feature(tmpl, j)).squaredNorm() + gamma * from;
    }
  }
  return d(t, std::min(t, len - 1));
}

TEST(Recognizer, TheNearestDemonstrationTermIsABandedDtw) {
  std::vector<HsmmModel> models;
  for (int s = 0; s < 2; ++s) {
    auto m = train_hsmm("shape" + std::to_string(s), synthetic_demos(s, 4, 40 + s), 0.01, {});
    ASSERT_TRUE(m.has_value());
    models.push_back(*m);
  }
  // A template shorter than the operator, so the band clamps at its end.
  models[1].templates[2].conservativeResize(90, Eigen::NoChange);
  RecognitionOptions opt;
  opt.template_sigma = 0.5;
  opt.template_band = 7;
  opt.template_velocity_s = 0.05;
  const Trajectory op = synthetic_demos(1, 1, 7).front();
  // memory 0: the current sample only; 0.05 s: gamma = exp(-0.2); 1000 s: nearly plain DTW.
  for (double memory : {0.0, 0.05, 1000.0}) {
    opt.template_memory_s = memory;
    const double gamma = memory > 0.0 ? std::exp(-0.01 / memory) : 0.0;
    auto rec = SkillRecognizer::create(models, opt);
    ASSERT_TRUE(rec.has_value()) << rec.error().message;
    int checked = 0;
    for (int t = 0; t < op.rows(); ++t) {
      ASSERT_TRUE(rec->update(op.row(t).transpose()).has_value());
      if (t % 17 != 0 && t != op.rows() - 1) continue;
      for (int s = 0; s < 2; ++s) {
        if (!std::isfinite(rec->log_likelihood(s))) continue;  // ruled out: no longer updated
        double expected = std::numeric_limits<double>::infinity();
        for (const auto& tm : models[s].templates) {
          expected = std::min(expected, brute_force_dtw(op, t, tm, 7, 0.05, 0.01, gamma));
        }
        EXPECT_NEAR(rec->template_cost(s), expected, 1e-9 * (1.0 + expected))
            << "t " << t << " memory " << memory;
        EXPECT_NEAR(rec->score(s), rec->log_likelihood(s) - expected / (2 * 0.25), 1e-6);
        ++checked;
      }
    }
    EXPECT_GE(checked, 9);  // every checked sample of skill 1, the first ones of skill 0
  }
  // sigma 0 switches the term off: the posterior is the HSMM's alone.
  opt.template_sigma = 0.0;
  auto hsmm_only = SkillRecognizer::create(models, opt);
  ASSERT_TRUE(hsmm_only.has_value());
  for (int t = 0; t < op.rows(); ++t)
    ASSERT_TRUE(hsmm_only->update(op.row(t).transpose()).has_value());
  EXPECT_EQ(hsmm_only->template_cost(0), 0.0);
  EXPECT_EQ(hsmm_only->score(0), hsmm_only->log_likelihood(0));
  // A model without templates (an older file) is a clear error unless the term is off; bad
  // options are errors too.
  models[0].templates.clear();
  EXPECT_TRUE(SkillRecognizer::create(models, opt).has_value());
  opt.template_sigma = 0.5;
  auto no_templates = SkillRecognizer::create(models, opt);
  ASSERT_FALSE(no_templates.has_value());
  EXPECT_NE(no_templates.error().message.find("shape0"), std::string::npos);
  EXPECT_NE(no_templates.error().message.find("template_sigma_cm: 0"), std::string::npos);
  for (auto bad :
       {RecognitionOptions{.template_sigma = -1.0}, RecognitionOptions{.template_band = -1},
        RecognitionOptions{.template_velocity_s = std::nan("")},
        RecognitionOptions{.template_memory_s = -0.1}, RecognitionOptions{.min_confidence = 1.0}}) {
    EXPECT_FALSE(SkillRecognizer::create(models, bad).has_value());
  }
}

TEST(Recognizer, PicksTheRightLetterOnHeldOutDemos) {
  // A fixed subset of letters with distinct shapes; the last two demos of each are held out.
  const std::vector<std::string> letters = {"C", "L", "O", "S", "W", "Z"};
  std::vector<HsmmModel> models;
  std::vector<std::pair<int, Trajectory>> held_out;
  for (size_t i = 0; i < letters.size(); ++i) {
    SAI_REQUIRE_DATA(data_dir() / (letters[i] + ".csv"));
    auto demos = load_demos_csv(data_dir() / (letters[i] + ".csv"));
    ASSERT_TRUE(demos.has_value()) << demos.error().message;
    auto train = select_demos(*demos, "first:-2");
    auto test = select_demos(*demos, "last:2");
    ASSERT_TRUE(train && test);
    auto m = train_hsmm(letters[i], *train, 0.01, {});
    ASSERT_TRUE(m.has_value()) << m.error().message;
    models.push_back(*m);
    for (const auto& t : *test) held_out.emplace_back(static_cast<int>(i), t);
  }
  auto rec = SkillRecognizer::create(models);
  ASSERT_TRUE(rec.has_value());
  int correct = 0;
  for (const auto& [truth, traj] : held_out) {
    rec->reset();
    for (int t = 0; t < traj.rows(); ++t)
      ASSERT_TRUE(rec->update(traj.row(t).transpose()).has_value());
    if (rec->recognised() == truth) ++correct;
  }
  EXPECT_GE(correct, static_cast<int>(held_out.size()) - 1) << correct << "/" << held_out.size();
}

TEST(SkillConfig, BuiltInDefaultsMatchTheInstalledYaml) {
  const auto d = default_skill_config();
  auto y = load_skill_config(default_skill_config_path());
  ASSERT_TRUE(y.has_value()) << y.error().message;
  EXPECT_EQ(d.hsmm.states, y->hsmm.states);
  EXPECT_DOUBLE_EQ(d.hsmm.tolerance, y->hsmm.tolerance);
  EXPECT_DOUBLE_EQ(d.hsmm.covariance_prior, y->hsmm.covariance_prior);
  EXPECT_DOUBLE_EQ(d.hsmm.shrinkage_count, y->hsmm.shrinkage_count);
  EXPECT_DOUBLE_EQ(d.hsmm.shrinkage_scale, y->hsmm.shrinkage_scale);
  EXPECT_DOUBLE_EQ(d.hsmm.emission_dof, y->hsmm.emission_dof);
  EXPECT_DOUBLE_EQ(d.sample_period_s, y->sample_period_s);
  const auto& a = d.params;
  const auto& b = y->params;
  EXPECT_DOUBLE_EQ(a.resample_step, b.resample_step);
  EXPECT_EQ(a.window, b.window);
  EXPECT_DOUBLE_EQ(a.rigid_error, b.rigid_error);
  EXPECT_DOUBLE_EQ(a.on_skill_error, b.on_skill_error);
  EXPECT_DOUBLE_EQ(a.alpha_step, b.alpha_step);
  EXPECT_DOUBLE_EQ(a.recognition.min_confidence, b.recognition.min_confidence);
  EXPECT_DOUBLE_EQ(a.recognition.template_sigma, b.recognition.template_sigma);
  EXPECT_EQ(a.recognition.template_band, b.recognition.template_band);
  EXPECT_DOUBLE_EQ(a.recognition.template_velocity_s, b.recognition.template_velocity_s);
  EXPECT_DOUBLE_EQ(a.recognition.template_memory_s, b.recognition.template_memory_s);
  EXPECT_DOUBLE_EQ(a.deadline_s, b.deadline_s);
  EXPECT_DOUBLE_EQ(a.update_period_s, b.update_period_s);
  EXPECT_DOUBLE_EQ(a.lqt_control_weight, b.lqt_control_weight);
  for (const auto* pair : {&a.rigid_cpd, &a.nonrigid_cpd}) {
    const auto& o = *pair;
    const auto& p = pair == &a.rigid_cpd ? b.rigid_cpd : b.nonrigid_cpd;
    EXPECT_DOUBLE_EQ(o.w, p.w);
    EXPECT_EQ(o.max_iterations, p.max_iterations);
    EXPECT_DOUBLE_EQ(o.tolerance, p.tolerance);
    EXPECT_DOUBLE_EQ(o.time_budget_s, p.time_budget_s);
    EXPECT_DOUBLE_EQ(o.beta, p.beta);
    EXPECT_DOUBLE_EQ(o.lambda, p.lambda);
    EXPECT_EQ(o.kernel, p.kernel);
    EXPECT_EQ(o.low_rank, p.low_rank);
    EXPECT_EQ(o.coarse_levels, p.coarse_levels);
    EXPECT_DOUBLE_EQ(o.coarse_switch, p.coarse_switch);
    EXPECT_EQ(o.accelerate, p.accelerate);
  }
}

// Writes `text` to a temporary skill config file and loads it (the file is removed again).
Result<SkillConfig> load_config_text(const std::string& name, const std::string& text) {
  const auto file = std::filesystem::temp_directory_path() / name;
  {
    std::ofstream os(file);
    os << text;
  }
  auto c = load_skill_config(file);
  std::filesystem::remove(file);
  return c;
}

// Each of `bad` is rejected with an error that names the file.
void expect_config_errors(const std::string& name, std::initializer_list<const char*> bad) {
  const auto file = (std::filesystem::temp_directory_path() / name).string();
  for (const char* text : bad) {
    auto r = load_config_text(name, text);
    ASSERT_FALSE(r.has_value()) << text;
    EXPECT_NE(r.error().message.find(file), std::string::npos) << r.error().message;
  }
}

TEST(SkillConfig, ReadsAndChecksTheCpdAccelerationKnobs) {
  auto c =
      load_config_text("sai_test_cpd_knobs.yaml",
                       "cpd:\n  coarse_levels: 0\n  coarse_switch: 2.5\n  accelerate: false\n");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  for (const auto* o : {&c->params.rigid_cpd, &c->params.nonrigid_cpd}) {
    EXPECT_EQ(o->coarse_levels, 0);
    EXPECT_DOUBLE_EQ(o->coarse_switch, 2.5);
    EXPECT_FALSE(o->accelerate);
  }
  expect_config_errors(
      "sai_test_cpd_knobs.yaml",
      {"cpd:\n  coarse_levels: 9\n", "cpd:\n  coarse_switch: 0\n", "cpd:\n  accelerate: maybe\n"});
}

TEST(SkillConfig, ReadsAndChecksTheOnSkillError) {
  auto c = load_config_text("sai_test_on_skill.yaml", "arbitration:\n  on_skill_error_cm: 0.002\n");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_DOUBLE_EQ(c->params.on_skill_error, 0.002);
  // Negative, above P_rigid_error (it is a far tighter test), or not a number: clear errors.
  expect_config_errors("sai_test_on_skill.yaml", {"arbitration:\n  on_skill_error_cm: -0.01\n",
                                                  "arbitration:\n  on_skill_error_cm: 0.5\n",
                                                  "arbitration:\n  on_skill_error_cm: tiny\n"});
}

TEST(SkillConfig, ReadsAndChecksTheNearestDemonstrationTerm) {
  auto c = load_config_text("sai_test_templates.yaml",
                            "recognition:\n  template_sigma_cm: 0\n  template_band: 4\n"
                            "  template_velocity_s: 0.2\n  template_memory_s: 0.5\n");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_EQ(c->params.recognition.template_sigma, 0.0);
  EXPECT_EQ(c->params.recognition.template_band, 4);
  EXPECT_DOUBLE_EQ(c->params.recognition.template_velocity_s, 0.2);
  EXPECT_DOUBLE_EQ(c->params.recognition.template_memory_s, 0.5);
  expect_config_errors(
      "sai_test_templates.yaml",
      {"recognition:\n  template_sigma_cm: -0.1\n", "recognition:\n  template_sigma_cm: .inf\n",
       "recognition:\n  template_band: -1\n", "recognition:\n  template_band: 2.5\n",
       "recognition:\n  template_velocity_s: fast\n", "recognition:\n  template_memory_s: -1\n",
       "recognition:\n  template_width: 3\n"});
}

}  // namespace
}  // namespace sai::host::skill
