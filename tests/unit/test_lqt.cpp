// LQT (eq. 2.45-2.49): tracks its reference, starts from the given state, rejects bad input.
#include "host/skill/lqt.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace sai::host::skill {
namespace {

LqtReference circle_reference(int t_len, double dt, double precision_pos, double precision_vel) {
  LqtReference ref;
  ref.means.resize(t_len, 4);
  const double w = 2 * std::numbers::pi / (t_len * dt);
  for (int t = 0; t < t_len; ++t) {
    const double a = w * t * dt;
    ref.means.row(t) << 5 * std::cos(a), 5 * std::sin(a), -5 * w * std::sin(a), 5 * w * std::cos(a);
    Eigen::Vector4d q(precision_pos, precision_pos, precision_vel, precision_vel);
    ref.precisions.push_back(q.asDiagonal());
  }
  return ref;
}

TEST(Lqt, TracksACircle) {
  const auto ref = circle_reference(300, 0.01, 1.0, 0.01);
  Eigen::Vector4d x0 = ref.means.row(0).transpose();
  auto xs = lqt_track(ref, x0, 0.01, 1e-5);
  ASSERT_TRUE(xs.has_value()) << xs.error().message;
  double worst = 0;
  for (int t = 0; t < xs->rows(); ++t) {
    worst = std::max(worst, (xs->row(t).head(2) - ref.means.row(t).head(2)).norm());
  }
  EXPECT_LT(worst, 0.05);
}

TEST(Lqt, StartsFromTheCurrentStateAndConverges) {
  const auto ref = circle_reference(300, 0.01, 1.0, 0.01);
  Eigen::Vector4d x0(0, 0, 0, 0);  // 5 cm off the reference, at rest
  auto xs = lqt_track(ref, x0, 0.01, 1e-5);
  ASSERT_TRUE(xs.has_value());
  EXPECT_TRUE(xs->row(0).transpose().isApprox(x0));
  EXPECT_LT((xs->row(299).head(2) - ref.means.row(299).head(2)).norm(), 0.05);
  EXPECT_TRUE(xs->allFinite());
}

TEST(Lqt, HoldsAConstantTargetWithZeroVelocity) {
  LqtReference ref;
  ref.means = Eigen::MatrixXd::Zero(200, 4);
  ref.means.col(0).setConstant(2.0);
  for (int t = 0; t < 200; ++t)
    ref.precisions.push_back(Eigen::Vector4d(1, 1, 0.1, 0.1).asDiagonal());
  auto xs = lqt_track(ref, Eigen::Vector4d(2.0, 0, 0, 0), 0.01, 1e-3);
  ASSERT_TRUE(xs.has_value());
  EXPECT_LT((xs->rowwise() - ref.means.row(0)).rowwise().norm().maxCoeff(), 1e-9);
}

TEST(Lqt, RejectsBadInput) {
  const auto ref = circle_reference(10, 0.01, 1.0, 0.01);
  EXPECT_FALSE(lqt_track(ref, Eigen::Vector2d(0, 0), 0.01, 1e-5).has_value());
  EXPECT_FALSE(lqt_track(ref, Eigen::Vector4d(std::nan(""), 0, 0, 0), 0.01, 1e-5).has_value());
  EXPECT_FALSE(lqt_track(ref, Eigen::Vector4d::Zero(), 0.0, 1e-5).has_value());
  EXPECT_FALSE(lqt_track(ref, Eigen::Vector4d::Zero(), 0.01, 0.0).has_value());
  EXPECT_FALSE(lqt_track(LqtReference{}, Eigen::Vector4d::Zero(), 0.01, 1e-5).has_value());
}

}  // namespace
}  // namespace sai::host::skill
