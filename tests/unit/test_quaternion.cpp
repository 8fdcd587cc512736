// sai::math quaternion helpers: Shepperd's method against Eigen, the eq. 4.45/4.46 error, the
// rate matrix of eq. 4.41, skew and roll-pitch-yaw.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "shared/math/quaternion.hpp"

namespace sai::math {
namespace {

Eigen::Quaterniond random_quaternion(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized();
}

// Same rotation up to the sign of the quaternion.
double quat_distance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return std::min((wxyz(a) - wxyz(b)).norm(), (wxyz(a) + wxyz(b)).norm());
}

TEST(Quaternion, SkewIsCrossProduct) {
  const Eigen::Vector3d v(0.3, -1.2, 2.5);
  const Eigen::Vector3d u(-0.7, 0.4, 1.1);
  EXPECT_LT((skew(v) * u - v.cross(u)).norm(), 1e-15);
  EXPECT_LT((skew(v) + skew(v).transpose()).norm(), 1e-15);
}

TEST(Quaternion, ShepperdMatchesEigenOnRandomRotations) {
  std::mt19937 rng(42);
  for (int i = 0; i < 10000; ++i) {
    const Eigen::Quaterniond ref = random_quaternion(rng);
    const Eigen::Matrix3d r = ref.toRotationMatrix();
    const Eigen::Quaterniond q = quaternion_from_rotation(r);
    EXPECT_LT(quat_distance(q, Eigen::Quaterniond(r)), 1e-12) << "i=" << i;
    EXPECT_LT(quat_distance(q, ref), 1e-12);
    EXPECT_GE(q.w(), 0.0);
    EXPECT_NEAR(q.norm(), 1.0, 1e-14);
    EXPECT_LT((q.toRotationMatrix() - r).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Quaternion, ShepperdNear180Degrees) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    // Angles within 1e-3 .. 1e-12 rad of pi, and exactly pi.
    const double eps = i == 0 ? 0.0 : std::pow(10.0, -3.0 - 9.0 * (i % 100) / 99.0);
    const double angle = std::numbers::pi - eps;
    const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    const Eigen::Quaterniond q = quaternion_from_rotation(r);
    EXPECT_LT(quat_distance(q, Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis))), 1e-12);
    EXPECT_LT(quat_distance(q, Eigen::Quaterniond(r)), 1e-12);
    EXPECT_LT((q.toRotationMatrix() - r).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_GE(q.w(), 0.0);
  }
  // The four Shepperd branches on the coordinate half-turns and the identity.
  for (const Eigen::Matrix3d& r :
       {Eigen::Matrix3d::Identity().eval(), Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix(),
        Eigen::Vector3d(-1, 1, -1).asDiagonal().toDenseMatrix(),
        Eigen::Vector3d(-1, -1, 1).asDiagonal().toDenseMatrix()}) {
    const Eigen::Quaterniond q = quaternion_from_rotation(r);
    EXPECT_LT((q.toRotationMatrix() - r).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(Quaternion, ErrorMatchesRelativeRotationAndVanishesOnlyWhenEqual) {
  std::mt19937 rng(3);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Quaterniond d = random_quaternion(rng);
    const Eigen::Quaterniond c = random_quaternion(rng);
    const Eigen::Vector3d e = quaternion_error(d, c);
    // Eq. 4.45: w_d p - w p_d - p_d x p  ==  vec(conj(d) * c).
    const Eigen::Vector3d eq445 = d.w() * c.vec() - c.w() * d.vec() - d.vec().cross(c.vec());
    EXPECT_LT((e - eq445).norm(), 1e-14);
    EXPECT_LT((e - (d.conjugate() * c).vec()).norm(), 1e-14);
    // |Delta p| = sin(angle / 2) of the relative rotation.
    const double angle = d.angularDistance(c);
    EXPECT_NEAR(e.norm(), std::sin(angle / 2.0), 1e-12);
    EXPECT_LT(quaternion_error(d, d).norm(), 1e-15);
    // Same orientation, other hemisphere: also zero.
    const Eigen::Quaterniond neg(-d.w(), -d.x(), -d.y(), -d.z());
    EXPECT_LT(quaternion_error(d, neg).norm(), 1e-15);
    if (angle > 1e-6) {
      EXPECT_GT(e.norm(), 0.0);
    }
  }
  // A small rotation about z gives an error along z of half the angle.
  const Eigen::Quaterniond d = Eigen::Quaterniond::Identity();
  const Eigen::Quaterniond c(Eigen::AngleAxisd(1e-3, Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(quaternion_error(d, c).z(), 0.5e-3, 1e-9);
  EXPECT_NEAR(quaternion_error(d, c).head<2>().norm(), 0.0, 1e-15);
}

// The world-frame error of RMRC / IK is the same error as eq. 4.46, rotated into the world:
// 2 vec(d conj(c)) = -2 sgn(w) R_d vec(conj(d) c); small rotations give the rotation vector.
TEST(Quaternion, AngularErrorIsTheWorldFrameFormOfTheQuaternionError) {
  std::mt19937 rng(5);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Quaterniond d = random_quaternion(rng);
    const Eigen::Quaterniond c = random_quaternion(rng);
    const double w = (d.conjugate() * c).w();
    const Eigen::Vector3d expect =
        -2.0 * (w < 0 ? -1.0 : 1.0) * (d.toRotationMatrix() * quaternion_error(d, c));
    EXPECT_LT((angular_error(d, c) - expect).norm(), 1e-12);
    const Eigen::Quaterniond neg(-c.w(), -c.x(), -c.y(), -c.z());
    EXPECT_LT((angular_error(d, c) - angular_error(d, neg)).norm(), 1e-14);
  }
  const Eigen::Quaterniond c = Eigen::Quaterniond::Identity();
  const Eigen::Quaterniond d(Eigen::AngleAxisd(1e-3, Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(angular_error(d, c).y(), 1e-3, 1e-9);
  EXPECT_NEAR(angular_error(d, c).norm(), 1e-3, 1e-9);
}

TEST(Quaternion, FromWxyzNormalisesAndFallsBackToIdentity) {
  const Eigen::Quaterniond q = quaternion_from_wxyz({2.0, 0.0, 0.0, 2.0});
  EXPECT_NEAR(q.norm(), 1.0, 1e-15);
  EXPECT_NEAR(q.w(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(q.z(), std::sqrt(0.5), 1e-15);
  EXPECT_TRUE(quaternion_from_wxyz({0.0, 0.0, 0.0, 0.0}).isApprox(Eigen::Quaterniond::Identity()));
  EXPECT_TRUE(quaternion_from_wxyz({NAN, 0.0, 0.0, 0.0}).isApprox(Eigen::Quaterniond::Identity()));
  EXPECT_TRUE(
      quaternion_from_wxyz({1.0, INFINITY, 0.0, 0.0}).isApprox(Eigen::Quaterniond::Identity()));
}

TEST(Quaternion, RateMatrixMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Quaterniond q = random_quaternion(rng);
    const Eigen::Vector3d w(n(rng), n(rng), n(rng));  // world-frame angular velocity
    const double h = 1e-6;
    auto step = [&](double t) {
      const Eigen::Quaterniond dq(Eigen::AngleAxisd(w.norm() * t, w.normalized()));
      return wxyz(dq * q);  // R(t) = exp(w^x t) R
    };
    const Eigen::Vector4d fd = (step(h) - step(-h)) / (2.0 * h);
    const Eigen::Vector4d an = 0.5 * quaternion_rate_matrix(q) * w;
    EXPECT_LT((fd - an).norm(), 1e-8) << "i=" << i;
  }
}

TEST(Quaternion, RpyRoundTripAndConvention) {
  // R = Rz(yaw) Ry(pitch) Rx(roll).
  const Eigen::Isometry3d t = pose_from_xyz_rpy({1, 2, 3}, {0.1, 0.2, 0.3});
  const Eigen::Matrix3d ref = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
  EXPECT_LT((t.linear() - ref).norm(), 1e-15);
  EXPECT_EQ(t.translation(), Eigen::Vector3d(1, 2, 3));
  std::mt19937 rng(5);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Matrix3d r = random_quaternion(rng).toRotationMatrix();
    const Eigen::Vector3d rpy = rpy_from_rotation(r);
    EXPECT_LT((pose_from_xyz_rpy(Eigen::Vector3d::Zero(), rpy).linear() - r).norm(), 1e-12);
  }
  for (double pitch : {std::numbers::pi / 2, -std::numbers::pi / 2}) {
    const Eigen::Matrix3d r = pose_from_xyz_rpy({0, 0, 0}, {0.4, pitch, -0.3}).linear();
    const Eigen::Vector3d rpy = rpy_from_rotation(r);
    EXPECT_LT((pose_from_xyz_rpy(Eigen::Vector3d::Zero(), rpy).linear() - r).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace sai::math
