// Skill-CPD: Delta_d resampling, Algorithm 3 registration, closest step, degenerate inputs.
#include "host/skill/skill_cpd.hpp"

#include "host/skill/skill_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <Eigen/Geometry>

namespace sai::host::skill {
namespace {

Trajectory curve(int n) {
  Trajectory t(n, 2);
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / (n - 1);
    t.row(i) << 8 * std::cos(4.0 * s) + 3 * s, 6 * std::sin(6.0 * s);
  }
  return t;
}

TEST(Resample, ConsecutivePointsAreExactlyDeltaDApart) {
  const Trajectory dense = curve(400);
  const Trajectory r = resample_by_distance(dense, 0.6);
  ASSERT_GT(r.rows(), 10);
  for (int i = 1; i < r.rows(); ++i) EXPECT_NEAR((r.row(i) - r.row(i - 1)).norm(), 0.6, 1e-12);
  EXPECT_TRUE(r.row(0).isApprox(dense.row(0)));
  EXPECT_LT(distance_to_polyline(r.row(r.rows() / 2).transpose(), dense), 0.01);
  // The online resampler gives the same points.
  DistanceResampler rs(0.6);
  std::vector<Eigen::VectorXd> pts;
  for (int i = 0; i < dense.rows(); ++i) rs.push(dense.row(i).transpose(), pts);
  ASSERT_EQ(static_cast<int>(pts.size()), r.rows());
  EXPECT_TRUE(to_trajectory(pts, 2).isApprox(r));
  // Degenerate: empty and identical points.
  EXPECT_EQ(resample_by_distance(Trajectory(0, 2), 0.6).rows(), 0);
  EXPECT_EQ(resample_by_distance(Trajectory::Constant(20, 2, 1.0), 0.6).rows(), 1);
}

TEST(RegisterSkill, TransformedCopyIsRegisteredAndTheSwitchIsOneStep) {
  const Trajectory skill = curve(300);  // dense reproduction in the learned frame
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(0.4).toRotationMatrix();
  const Trajectory op_dense =
      ((1.2 * skill * r.transpose()).rowwise() + Eigen::RowVector2d(10, -3));
  const Trajectory op = resample_by_distance(op_dense, 0.6);
  const int td = static_cast<int>(0.4 * op.rows());
  SkillCpdParams p = default_skill_config().params;
  p.rigid_cpd.time_budget_s = 0.0;
  auto reg = register_skill(op.topRows(td + 1), skill, 0.4, p);
  ASSERT_TRUE(reg.has_value()) << reg.error().message;
  // A prefix registered onto a prefix: the unmatched ends bias the scale by a few per cent.
  EXPECT_NEAR(reg->rigid.scale, 1.2, 0.06)
      << "scale " << reg->rigid.scale << " iterations " << reg->rigid.iterations << " stop "
      << to_string(reg->rigid.stop) << " E " << reg->rigid_error << " nonrigid " << reg->non_rigid;
  EXPECT_LT(reg->rigid_error, 0.1);
  // First goal exactly Delta_d from the robot, then on the operator's future path.
  EXPECT_NEAR((reg->refined.row(0) - op.row(td)).norm(), 0.6, 1e-9);
  for (int i = 0; i < std::min<int>(15, reg->refined.rows()); ++i) {
    EXPECT_LT(distance_to_polyline(reg->refined.row(i).transpose(), op_dense), 0.3) << i;
  }
  for (int i = 1; i < reg->refined.rows(); ++i) {
    EXPECT_LE((reg->refined.row(i) - reg->refined.row(i - 1)).norm(), 0.6 + 1e-9);
  }
  EXPECT_TRUE(reg->refined.allFinite());
  // apply() evaluates the registration anywhere: the whole skill lands on the operator's path.
  const Trajectory applied = reg->apply(skill);
  ASSERT_EQ(applied.rows(), skill.rows());
  for (int i = 0; i < applied.rows(); i += 30) {
    EXPECT_LT(distance_to_polyline(applied.row(i).transpose(), op_dense), 1.0) << i;
  }
}

// The operator draws the learned skill itself, transformed, at the skill's own pace (the paper's
// premise, §5.3.4.1). The raw samples then correspond one-to-one to the skill's rows, and the
// time-aligned similarity recovers the transform exactly, even on a straight prefix (the first
// stroke of a letter), where a similarity from geometry alone is loose along the stroke.
TEST(RegisterSkill, TimedSamplesRecoverTheSimilarityExactly) {
  Trajectory skill(200, 2);  // a straight stroke, then a turn
  for (int i = 0; i < 200; ++i) {
    const double s = i / 199.0;
    skill.row(i) << (s < 0.5 ? 16 * s : 8 + 6 * std::sin(4 * (s - 0.5))),
        (s < 0.5 ? 0.0 : 6 * (1 - std::cos(4 * (s - 0.5))));
  }
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(0.5).toRotationMatrix();
  const Trajectory op_dense = ((1.3 * skill * r.transpose()).rowwise() + Eigen::RowVector2d(4, -2));
  const int n = 80;  // 40 %, still on the straight stroke
  const Trajectory timed = op_dense.topRows(n);
  const Trajectory op = resample_by_distance(timed, 0.6, true);
  SkillCpdParams p = default_skill_config().params;
  p.rigid_cpd.time_budget_s = 0.0;
  auto reg = register_skill(op, skill, 0.4, p, &timed);
  ASSERT_TRUE(reg.has_value()) << reg.error().message;
  EXPECT_NEAR(reg->rigid.scale, 1.3, 1e-9);
  EXPECT_NEAR(std::atan2(reg->rigid.rotation(1, 0), reg->rigid.rotation(0, 0)), 0.5, 1e-9);
  EXPECT_TRUE(reg->on_skill);
  EXPECT_LT(reg->timed_residual, 1e-9);
  EXPECT_FALSE(reg->non_rigid);
  // The whole skill lands on the operator's future path, the turn included.
  const Trajectory applied = reg->apply(skill);
  EXPECT_LT((applied - op_dense).rowwise().norm().maxCoeff(), 1e-9);
  // Timed samples that do not keep the skill's pace (the operator is 30 % slower) do not fit the
  // path better than the geometric registration, which is then kept.
  Trajectory slow(n, 2);
  for (int i = 0; i < n; ++i) slow.row(i) = op_dense.row(static_cast<int>(0.7 * i));
  const Trajectory op_slow = resample_by_distance(slow, 0.6, true);
  auto geometric = register_skill(op_slow, skill, 0.4, p);
  auto with_slow = register_skill(op_slow, skill, 0.4, p, &slow);
  ASSERT_TRUE(geometric.has_value() && with_slow.has_value());
  EXPECT_FALSE(with_slow->on_skill);
  EXPECT_GT(with_slow->timed_residual, p.on_skill_error);
  EXPECT_FALSE(geometric->on_skill);
  EXPECT_EQ(geometric->timed_residual, std::numeric_limits<double>::infinity());
  // Malformed timed samples are ignored, not an error.
  const Trajectory too_long = Trajectory::Zero(skill.rows() + 1, 2);
  Trajectory nan = timed;
  nan(3, 1) = std::nan("");
  for (const Trajectory* bad : {&too_long, static_cast<const Trajectory*>(&nan)}) {
    auto r2 = register_skill(op, skill, 0.4, p, bad);
    ASSERT_TRUE(r2.has_value()) << r2.error().message;
    EXPECT_TRUE(r2->refined.allFinite());
  }
}

TEST(RegisterSkill, DegenerateInputsAreErrors) {
  const Trajectory skill = curve(100);
  SkillCpdParams p;
  EXPECT_FALSE(register_skill(Trajectory(0, 2), skill, 0.4, p).has_value());
  EXPECT_FALSE(register_skill(skill.topRows(1), skill, 0.4, p).has_value());
  EXPECT_FALSE(register_skill(skill, Trajectory(1, 2), 0.4, p).has_value());
  Trajectory nan = skill;
  nan(5, 0) = std::nan("");
  EXPECT_FALSE(register_skill(nan, skill, 0.4, p).has_value());
  // Identical operator points: a finite (translation-only) result.
  auto still = register_skill(Trajectory::Constant(5, 2, 1.0), skill, 0.4, p);
  if (still) {
    EXPECT_TRUE(still->refined.allFinite());
  }
}

}  // namespace
}  // namespace sai::host::skill
