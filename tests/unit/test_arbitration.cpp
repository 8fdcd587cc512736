// Arbitration on scripted dropouts (issue 5 §5): Direct -> Skill -> Takeover (alpha steps) ->
// Direct; holds when nothing is recognised; never a NaN goal.
#include "host/skill/arbitration.hpp"
#include "host/skill/lqt.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdlib>
#include <limits>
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
        tr.row(t) << 8 * std::cos(1.5 * std::numbers::pi * s),
            8 * std::sin(1.5 * std::numbers::pi * s);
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

// The three skills, trained once per test binary: the training is deterministic and is not what
// these tests check (test_hsmm does); retraining them for every Arbitrator made this binary
// several times slower (83 s under ASan + UBSan on the loaded VM, most of it in train_hsmm).
const std::vector<HsmmModel>& models() {
  static const std::vector<HsmmModel> trained = [] {
    std::vector<HsmmModel> m;
    for (int s = 0; s < 3; ++s) {
      HsmmTrainOptions o;
      o.states = 8;
      auto r = train_hsmm("shape" + std::to_string(s), demos(s, 5, 40 + s), 0.01, o);
      if (!r) {
        ADD_FAILURE() << "training shape " << s << ": " << r.error().message;
        std::abort();
      }
      m.push_back(*r);
    }
    return m;
  }();
  return trained;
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
    for (size_t k = 1; k < goals.size(); ++k)
      EXPECT_LE((goals[k] - goals[k - 1]).norm(), 0.6 + 1e-9);
  }
  // Reconnection: takeover with alpha 0, 0.1, ..., 0.9, then (alpha = 1) the goal reaches the
  // operator at <= Delta_d per tick and direct teleoperation resumes.
  i = 100;
  Eigen::VectorXd prev = goals.back();
  bool direct = false;
  for (int k = 0; k < 40 && i < op.rows(); ++k, ++i) {
    ASSERT_TRUE(arb->push_sample(i, op.row(i).transpose()).has_value());
    const Goal g = arb->tick(i);
    ASSERT_TRUE(g.position.allFinite());
    if (GetParam() == SharedAutonomy::kNone) {
      EXPECT_EQ(g.mode, ArbitrationMode::kDirect);
      continue;
    }
    EXPECT_LE((g.position - prev).norm(), p.resample_step + 1e-9) << k;
    prev = g.position;
    if (k < 10) {
      EXPECT_EQ(g.mode, ArbitrationMode::kTakeover) << k;
      EXPECT_NEAR(g.alpha, 0.1 * k, 1e-9);
    } else if (g.mode == ArbitrationMode::kTakeover) {
      EXPECT_FALSE(direct) << "back to takeover after direct, tick " << k;
      EXPECT_EQ(g.alpha, 1.0);
    } else {
      EXPECT_EQ(g.mode, ArbitrationMode::kDirect);
      EXPECT_EQ(g.alpha, 1.0);
      direct = true;
    }
  }
  if (GetParam() != SharedAutonomy::kNone) {
    EXPECT_TRUE(direct) << "the hand-back never reached the operator";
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
  // The operator is back within Delta_d of the held goal: direct at once.
  ASSERT_TRUE(arb->push_sample(9, Eigen::Vector2d(0.2, 0.0)).has_value());
  EXPECT_EQ(arb->tick(9).mode, ArbitrationMode::kDirect);
}

// The operator comes back far from a held goal (nothing recognised): the goal walks to the
// operator at Delta_d per tick (kTakeover, alpha = 1), then direct; kNone jumps back at once.
TEST(Arbitration, HoldHandsBackAtDeltaDPerTick) {
  for (auto policy :
       {SharedAutonomy::kSkillCpd, SharedAutonomy::kStandard, SharedAutonomy::kNone}) {
    SkillCpdParams p;
    auto arb = Arbitrator::create(models(), p, policy);
    ASSERT_TRUE(arb.has_value());
    ASSERT_TRUE(arb->push_sample(0, Eigen::Vector2d(0.0, 0.0)).has_value());
    Eigen::VectorXd prev = arb->tick(0).position;
    arb->on_dropout(1);
    EXPECT_EQ(arb->tick(1).mode, ArbitrationMode::kHold);
    ASSERT_TRUE(arb->push_sample(2, Eigen::Vector2d(5.0, 0.0)).has_value());
    int takeover = 0;
    for (int k = 0; k < 20; ++k) {
      const Goal g = arb->tick(2 + k);
      ASSERT_TRUE(g.valid && g.position.allFinite());
      if (policy == SharedAutonomy::kNone) {
        EXPECT_EQ(g.mode, ArbitrationMode::kDirect);
        EXPECT_TRUE(g.position.isApprox(Eigen::Vector2d(5.0, 0.0)));
        break;
      }
      EXPECT_LE((g.position - prev).norm(), p.resample_step + 1e-9);
      prev = g.position;
      if (g.mode == ArbitrationMode::kTakeover) ++takeover;
    }
    if (policy != SharedAutonomy::kNone) {
      EXPECT_EQ(takeover, 8);  // 5 cm at 0.6 cm per tick: 8 rate-limited ticks, then direct
      EXPECT_EQ(arb->mode(), ArbitrationMode::kDirect);
      EXPECT_TRUE(prev.isApprox(Eigen::Vector2d(5.0, 0.0)));
    }
  }
}

// Degenerate inputs: no samples, one sample, identical samples, NaN bursts, reconnection without
// samples, repeated dropouts: never a NaN goal, never a crash.
TEST(Arbitration, DegenerateInputsNeverGiveNaNGoals) {
  for (auto policy :
       {SharedAutonomy::kSkillCpd, SharedAutonomy::kStandard, SharedAutonomy::kNone}) {
    auto arb = Arbitrator::create(models(), SkillCpdParams{}, policy);
    ASSERT_TRUE(arb.has_value());
    // Dropout before any sample: no goal at all.
    arb->on_dropout(0);
    for (int k = 0; k < 3; ++k) EXPECT_FALSE(arb->tick(k).valid);
    arb->on_reconnect(3);
    EXPECT_FALSE(arb->tick(3).valid);
    // One sample, then identical samples, then a dropout.
    for (int k = 0; k < 30; ++k) {
      ASSERT_TRUE(arb->push_sample(k, Eigen::Vector2d(1.0, 2.0)).has_value());
      const Goal g = arb->tick(k);
      ASSERT_TRUE(g.valid);
      EXPECT_TRUE(g.position.isApprox(Eigen::Vector2d(1.0, 2.0)));
    }
    arb->on_dropout(30);
    for (int k = 0; k < 10; ++k) {
      const Goal g = arb->tick(30 + k);
      ASSERT_TRUE(g.valid);
      ASSERT_TRUE(g.position.allFinite());
    }
    // NaN / Inf samples while reconnecting are rejected; the goal stays finite.
    EXPECT_FALSE(arb->push_sample(40, Eigen::Vector2d(std::nan(""), 1.0)).has_value());
    EXPECT_FALSE(arb->push_sample(40, Eigen::Vector2d(std::numeric_limits<double>::infinity(), 1.0))
                     .has_value());
    arb->on_reconnect(40);
    for (int k = 0; k < 5; ++k) ASSERT_TRUE(arb->tick(40 + k).position.allFinite());
    // Dropout / reconnection flapping every tick.
    for (int k = 0; k < 40; ++k) {
      if (k % 2 == 0) {
        arb->on_dropout(50 + k);
      } else {
        ASSERT_TRUE(arb->push_sample(50 + k, Eigen::Vector2d(1.0 + 0.3 * k, 2.0)).has_value());
      }
      const Goal g = arb->tick(50 + k);
      ASSERT_TRUE(g.valid);
      ASSERT_TRUE(g.position.allFinite());
    }
    EXPECT_EQ(arb->status().rejected_samples, 2);
  }
}

TEST(Arbitration, RejectsBadConfiguration) {
  SkillCpdParams p;
  p.alpha_step = 0.0;
  EXPECT_FALSE(Arbitrator::create(models(), p).has_value());
  EXPECT_FALSE(Arbitrator::create({}, SkillCpdParams{}).has_value());
}

// Issue 5 goal: the goal never moves more than Delta_d per tick through a dropout, the skill and
// the hand-back, for every transform of the §5.4.2 experiment (the operator draws two samples,
// ~0.5 cm, per tick; after the end of the stroke it stops and the hand-back must finish).
TEST(Arbitration, GoalStepNeverExceedsDeltaDThroughDropoutAndHandBack) {
  const auto ms = models();
  const Trajectory base = demos(0, 1, 4242).front();
  const Eigen::RowVector2d c = base.colwise().mean();
  auto transformed = [&](const Eigen::Matrix2d& lin, const Eigen::RowVector2d& shift) {
    return Trajectory(((base.rowwise() - c) * lin.transpose()).rowwise() + (c + shift));
  };
  auto rot = [](double deg) {
    return Eigen::Matrix2d(Eigen::Rotation2Dd(deg * std::numbers::pi / 180.0).toRotationMatrix());
  };
  const std::vector<std::pair<std::string, Trajectory>> ops = {
      {"identity", base},
      {"translate +10", transformed(Eigen::Matrix2d::Identity(), {10, 0})},
      {"translate -10", transformed(Eigen::Matrix2d::Identity(), {-10, 0})},
      {"rotate +30", transformed(rot(30), {0, 0})},
      {"rotate -30", transformed(rot(-30), {0, 0})},
      {"scale 1.3", transformed(1.3 * Eigen::Matrix2d::Identity(), {0, 0})},
      {"scale 1/1.3", transformed(Eigen::Matrix2d::Identity() / 1.3, {0, 0})},
  };
  for (auto policy : {SharedAutonomy::kStandard, SharedAutonomy::kSkillCpd}) {
    int skill_ticks = 0, takeover_ticks = 0;
    for (const auto& [name, op] : ops) {
      for (int dropout_ticks : {5, 15, 40}) {
        SkillCpdParams p;
        auto arb = Arbitrator::create(ms, p, policy);
        ASSERT_TRUE(arb.has_value());
        const std::string what = std::string(to_string(policy)) + " " + name + " dropout " +
                                 std::to_string(dropout_ticks);
        int i = 0, tick = 0;
        Eigen::VectorXd prev;
        double worst = 0.0;
        bool dropped = false, back_to_direct = false;
        int drop_end = -1;
        for (; tick < 400; ++tick) {
          if (!dropped && i >= 60) {
            arb->on_dropout(tick);
            dropped = true;
            drop_end = tick + dropout_ticks;
          }
          const bool disconnected = dropped && tick < drop_end;
          for (int r = 0; r < 2 && i < op.rows(); ++r, ++i) {
            if (!disconnected) {
              ASSERT_TRUE(arb->push_sample(tick, op.row(i).transpose()).has_value());
            }
          }
          if (dropped && !disconnected && tick == drop_end) arb->on_reconnect(tick);
          const Goal g = arb->tick(tick);
          ASSERT_TRUE(g.valid) << what;
          ASSERT_TRUE(g.position.allFinite()) << what;
          if (dropped && prev.size() > 0) worst = std::max(worst, (g.position - prev).norm());
          skill_ticks += g.mode == ArbitrationMode::kSkill ? 1 : 0;
          takeover_ticks += g.mode == ArbitrationMode::kTakeover ? 1 : 0;
          prev = g.position;
          if (dropped && tick >= drop_end && g.mode == ArbitrationMode::kDirect) {
            back_to_direct = true;
            if (i >= op.rows()) break;
          }
        }
        EXPECT_LE(worst, p.resample_step + 1e-9) << what;
        EXPECT_TRUE(back_to_direct) << what << ": mode " << to_string(arb->mode());
        EXPECT_LT((prev - op.bottomRows(1).transpose()).norm(), p.resample_step)
            << what << ": the goal did not end at the operator";
      }
    }
    EXPECT_GT(skill_ticks, 100) << to_string(policy)
                                << ": the scripted dropouts never used the skill";
    EXPECT_GT(takeover_ticks, 50) << to_string(policy);
  }
}

// The paper's "identical skill" case (Table 5.1): the operator draws the skill's own reproduction,
// untransformed, translated, rotated or scaled about its centroid, at the skill's pace. The
// registration then explains the operator exactly (the time-aligned similarity), so the robot
// continues on the operator's own Delta_d points through the dropout; at the reconnection the
// operator's path resumes from the robot's goal (not from the first new sample, which would shift
// every later point by up to Delta_d), so the hand-back and the direct teleoperation after it stay
// on those points too (the eval's time-indexed ground truth).
TEST(Arbitration, OperatorWhoDrawsTheSkillItselfIsFollowedOnItsOwnDeltaDPoints) {
  const auto ms = models();
  SkillCpdParams p;
  p.rigid_cpd.time_budget_s = 0.0;
  p.nonrigid_cpd.time_budget_s = 0.0;
  struct Case {
    const char* what;
    double angle, scale;
    Eigen::Vector2d shift;
  };
  const Case cases[] = {{"identity", 0.0, 1.0, {0, 0}},
                        {"translated", 0.0, 1.0, {10, 0}},
                        {"rotated", 30.0, 1.0, {0, 0}},
                        {"scaled", 0.0, 1.3, {0, 0}}};
  for (size_t m = 0; m < ms.size(); ++m) {
    Eigen::VectorXd x0 = Eigen::VectorXd::Zero(4);
    x0.head(2) = ms[m].origin;
    auto repro = reproduce_skill(ms[m], x0, 0.0, p.lqt_control_weight);
    ASSERT_TRUE(repro.has_value()) << repro.error().message;
    for (const Case& c : cases) {
      const std::string what = ms[m].name + " " + c.what;
      const Eigen::RowVector2d centroid = repro->colwise().mean();
      const Eigen::Matrix2d lin =
          c.scale * Eigen::Rotation2Dd(c.angle * std::numbers::pi / 180.0).toRotationMatrix();
      const Trajectory raw =
          (((repro->rowwise() - centroid) * lin.transpose()).rowwise() + centroid).rowwise() +
          c.shift.transpose();
      std::vector<Eigen::VectorXd> truth;
      std::vector<int> emitted_at;
      DistanceResampler rs(p.resample_step);
      for (int i = 0; i < raw.rows(); ++i) {
        const size_t before = truth.size();
        rs.push(raw.row(i).transpose(), truth);
        for (size_t j = before; j < truth.size(); ++j) emitted_at.push_back(i);
      }
      const int steps = static_cast<int>(truth.size());
      ASSERT_GT(steps, 25) << what;
      auto arb = Arbitrator::create(ms, p, SharedAutonomy::kSkillCpd);
      ASSERT_TRUE(arb.has_value());
      const int drop_start = static_cast<int>(0.4 * steps), drop_end = drop_start + 10;
      int next_raw = 0, skill_ticks = 0;
      double worst_skill = 0.0, worst_after = 0.0;
      Eigen::VectorXd last_skill_goal;
      for (int k = 0; k < steps; ++k) {
        if (k == drop_start) {
          ASSERT_EQ(arb->recognizer().recognised(), static_cast<int>(m)) << what;
          arb->on_dropout(k);
        }
        const bool disconnected = k >= drop_start && k < drop_end;
        if (disconnected) {
          next_raw = emitted_at[k] + 1;  // lost
        } else {
          for (; next_raw <= emitted_at[k]; ++next_raw) {
            ASSERT_TRUE(arb->push_sample(k, raw.row(next_raw).transpose()).has_value());
          }
          if (k == drop_end) {
            // The path restarts at the robot's goal: the skill kept up with the operator.
            const Trajectory path = arb->operator_path();
            bool found = false;
            for (int r = 0; r < path.rows(); ++r) {
              found = found || (path.row(r).transpose() - last_skill_goal).norm() < 1e-12;
            }
            EXPECT_TRUE(found) << what
                               << ": the operator's path did not resume from the robot's goal";
          }
        }
        const Goal g = arb->tick(k);
        ASSERT_TRUE(g.valid);
        const double err = (g.position - truth[k]).norm();
        if (g.mode == ArbitrationMode::kSkill) {
          ++skill_ticks;
          last_skill_goal = g.position;
          worst_skill = std::max(worst_skill, err);
        }
        if (k >= drop_end) worst_after = std::max(worst_after, err);
      }
      EXPECT_EQ(skill_ticks, drop_end - drop_start) << what;
      EXPECT_LT(worst_skill, 1e-6) << what << ": the robot left the operator's Delta_d points";
      EXPECT_LT(worst_after, 1e-6) << what << ": the hand-back slipped off the operator's phase";
    }
  }
}

// A dropout before anything is recognised holds; the operator comes back far away, so the
// hand-back from the hold takes many ticks; a second dropout during it must not send the goal back
// to the old held point (the hand-back's "skill" is that point): it switches as from Direct (to
// the skill if one is recognised by now, else a hold where the goal is).
TEST(Arbitration, DropoutDuringTheHandBackFromAHoldDoesNotReturnToTheHeldPoint) {
  for (auto policy : {SharedAutonomy::kSkillCpd, SharedAutonomy::kStandard}) {
    SkillCpdParams p;
    auto arb = Arbitrator::create(models(), p, policy);
    ASSERT_TRUE(arb.has_value());
    const Trajectory op = demos(1, 1, 99).front();  // x rises from -8 to 8
    int tick = 0;
    for (int i = 0; i < 3; ++i) {
      ASSERT_TRUE(arb->push_sample(tick, op.row(i).transpose()).has_value());
      (void)arb->tick(tick++);
    }
    arb->on_dropout(tick);
    const Goal hold = arb->tick(tick++);
    ASSERT_EQ(hold.mode, ArbitrationMode::kHold);
    const Eigen::VectorXd held = hold.position;
    // Back 6 cm further on: a rate-limited hand-back of ~10 ticks.
    int i = 60;
    Eigen::VectorXd at_redrop;
    for (int k = 0; k < 4; ++k, ++tick) {
      for (int r = 0; r < 2; ++r, ++i)
        ASSERT_TRUE(arb->push_sample(tick, op.row(i).transpose()).has_value());
      const Goal g = arb->tick(tick);
      ASSERT_EQ(g.mode, ArbitrationMode::kTakeover) << to_string(policy);
      at_redrop = g.position;
    }
    ASSERT_GT(at_redrop(0), held(0) + 1.0);
    arb->on_dropout(tick);
    Eigen::VectorXd prev = at_redrop;
    for (int k = 0; k < 15; ++k, ++tick) {
      const Goal g = arb->tick(tick);
      ASSERT_TRUE(g.valid && g.position.allFinite());
      EXPECT_TRUE(g.mode == ArbitrationMode::kSkill || g.mode == ArbitrationMode::kHold)
          << to_string(g.mode);
      EXPECT_LE((g.position - prev).norm(), p.resample_step + 1e-9);
      EXPECT_GT((g.position - held).norm(), (at_redrop - held).norm() - 1e-9)
          << to_string(policy) << ": the goal went back towards the old held point";
      prev = g.position;
    }
  }
}

}  // namespace
}  // namespace sai::host::skill
