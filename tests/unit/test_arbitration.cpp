// Arbitration on scripted dropouts (issue 5 §5): Direct -> Skill -> Takeover (alpha steps) ->
// Direct; holds when nothing is recognised; never a NaN goal.
#include "host/skill/arbitration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace sai::host::skill {
namespace {

std::vector<Trajectory> demos(int shape, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.03);
  std::vector<Trajectory> out;
  for (int n = 0; n < count; ++n) {
    Trajectory tr(150, 2);
    for (int t = 0; t < 150; ++t) {
      const double s = t / 149.0;
      if (shape == 0) {
        tr.row(t) << 8 * std::cos(1.5 * std::numbers::pi * s), 8 * std::sin(1.5 * std::numbers::pi * s);
      } else if (shape == 1) {
        tr.row(t) << -8 + 16 * s, 3 * std::sin(2 * std::numbers::pi * s);
      } else {
        tr.row(t) << 4 * std::sin(2 * std::numbers::pi * s), 8 - 16 * s;
      }
      tr(t, 0) += noise(rng);
      tr(t, 1) += noise(rng);
    }
    out.push_back(tr);
  }
  return out;
}

std::vector<HsmmModel> models() {
  std::vector<HsmmModel> m;
  for (int s = 0; s < 3; ++s) {
    HsmmTrainOptions o;
    o.states = 8;
    auto r = train_hsmm("shape" + std::to_string(s), demos(s, 5, 40 + s), 0.01, o);
    EXPECT_TRUE(r.has_value());
    m.push_back(*r);
  }
  return m;
}

class ArbitrationTest : public ::testing::TestWithParam<SharedAutonomy> {};

TEST_P(ArbitrationTest, ScriptedDropoutSwitchesAndHandsBack) {
  SkillCpdParams p;
  auto arb = Arbitrator::create(models(), p, GetParam());
  ASSERT_TRUE(arb.has_value()) << arb.error().message;
  EXPECT_FALSE(arb->tick(0).valid);  // nothing before the first sample
  const Trajectory op = demos(0, 1, 777).front();
  int i = 0;
  // Direct for 40 %: one operator sample per tick (tick = sample here).
  for (; i < 60; ++i) {
    ASSERT_TRUE(arb->push_sample(i, op.row(i).transpose()).has_value());
    const Goal g = arb->tick(i);
    ASSERT_TRUE(g.valid);
    EXPECT_EQ(g.mode, ArbitrationMode::kDirect);
    EXPECT_EQ(g.alpha, 1.0);
  }
  EXPECT_EQ(arb->status().skill_name, "shape0");
  arb->on_dropout(i);
  const Eigen::VectorXd before = arb->tick(i).position;
  const ArbitrationMode expected =
      GetParam() == SharedAutonomy::kNone ? ArbitrationMode::kHold : ArbitrationMode::kSkill;
  EXPECT_EQ(arb->mode(), expected);
  std::vector<Eigen::VectorXd> goals;
  for (int k = 0; k < 20; ++k) {
    const Goal g = arb->tick(i + k);
    ASSERT_TRUE(g.valid);
    ASSERT_TRUE(g.position.allFinite());
    EXPECT_EQ(g.mode, expected);
    goals.push_back(g.position);
  }
  if (GetParam() == SharedAutonomy::kNone) {
    EXPECT_TRUE(goals.back().isApprox(before));  // held
  } else {
    EXPECT_GT((goals.back() - before).norm(), 3.0);  // kept drawing
    for (size_t k = 1; k < goals.size(); ++k) EXPECT_LE((goals[k] - goals[k - 1]).norm(), 0.6 + 1e-9);
  }
  // Reconnection: takeover with alpha 0, 0.1, ..., 0.9, then direct.
  i = 100;
  for (int k = 0; k < 12; ++k, ++i) {
    ASSERT_TRUE(arb->push_sample(i, op.row(i).transpose()).has_value());
    const Goal g = arb->tick(i);
    ASSERT_TRUE(g.position.allFinite());
    if (GetParam() == SharedAutonomy::kNone) {
      EXPECT_EQ(g.mode, ArbitrationMode::kDirect);
    } else if (k < 10) {
      EXPECT_EQ(g.mode, ArbitrationMode::kTakeover) << k;
      EXPECT_NEAR(g.alpha, 0.1 * k, 1e-9);
    } else {
      EXPECT_EQ(g.mode, ArbitrationMode::kDirect);
      EXPECT_EQ(g.alpha, 1.0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Policies, ArbitrationTest,
                         ::testing::Values(SharedAutonomy::kNone, SharedAutonomy::kStandard,
                                           SharedAutonomy::kSkillCpd));

TEST(Arbitration, HoldsWhenNothingIsRecognisedAndRejectsNaN) {
  auto arb = Arbitrator::create(models(), SkillCpdParams{}, SharedAutonomy::kSkillCpd);
  ASSERT_TRUE(arb.has_value());
  // Two samples: far too early to recognise anything.
  ASSERT_TRUE(arb->push_sample(0, Eigen::Vector2d(0.0, 0.0)).has_value());
  ASSERT_TRUE(arb->push_sample(1, Eigen::Vector2d(0.1, 0.0)).has_value());
  const Goal direct = arb->tick(1);
  EXPECT_FALSE(arb->push_sample(2, Eigen::Vector2d(std::nan(""), 0.0)).has_value());
  EXPECT_FALSE(arb->push_sample(2, Eigen::Vector3d(0, 0, 0)).has_value());
  EXPECT_EQ(arb->status().rejected_samples, 2);
  arb->on_dropout(3);
  for (int k = 0; k < 5; ++k) {
    const Goal g = arb->tick(3 + k);
    ASSERT_TRUE(g.valid);
    EXPECT_TRUE(g.position.allFinite());
    EXPECT_TRUE(g.position.isApprox(direct.position));
    EXPECT_EQ(g.mode, ArbitrationMode::kHold);
  }
  ASSERT_TRUE(arb->push_sample(9, Eigen::Vector2d(0.2, 0.0)).has_value());
  EXPECT_EQ(arb->tick(9).mode, ArbitrationMode::kDirect);
}

TEST(Arbitration, RejectsBadConfiguration) {
  SkillCpdParams p;
  p.alpha_step = 0.0;
  EXPECT_FALSE(Arbitrator::create(models(), p).has_value());
  EXPECT_FALSE(Arbitrator::create({}, SkillCpdParams{}).has_value());
}

}  // namespace
}  // namespace sai::host::skill
