#include "shared/math/quaternion.hpp"

#include <cmath>

namespace sai::math {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(),  //
      v.z(), 0.0, -v.x(),   //
      -v.y(), v.x(), 0.0;
  return s;
}

Eigen::Quaterniond quaternion_from_rotation(const Eigen::Matrix3d& r) {
  // Shepperd (1978): of 4w^2, 4x^2, 4y^2, 4z^2 (each a linear function of the diagonal) take the
  // largest, take its square root, and get the other three from the off-diagonal sums.
  const double tr = r(0, 0) + r(1, 1) + r(2, 2);
  double w;
  double x;
  double y;
  double z;
  if (tr >= r(0, 0) && tr >= r(1, 1) && tr >= r(2, 2)) {
    const double s = std::sqrt(1.0 + tr) * 2.0;  // 4w
    w = 0.25 * s;
    x = (r(2, 1) - r(1, 2)) / s;
    y = (r(0, 2) - r(2, 0)) / s;
    z = (r(1, 0) - r(0, 1)) / s;
  } else if (r(0, 0) >= r(1, 1) && r(0, 0) >= r(2, 2)) {
    const double s = std::sqrt(1.0 + 2.0 * r(0, 0) - tr) * 2.0;  // 4x
    w = (r(2, 1) - r(1, 2)) / s;
    x = 0.25 * s;
    y = (r(0, 1) + r(1, 0)) / s;
    z = (r(0, 2) + r(2, 0)) / s;
  } else if (r(1, 1) >= r(2, 2)) {
    const double s = std::sqrt(1.0 + 2.0 * r(1, 1) - tr) * 2.0;  // 4y
    w = (r(0, 2) - r(2, 0)) / s;
    x = (r(0, 1) + r(1, 0)) / s;
    y = 0.25 * s;
    z = (r(1, 2) + r(2, 1)) / s;
  } else {
    const double s = std::sqrt(1.0 + 2.0 * r(2, 2) - tr) * 2.0;  // 4z
    w = (r(1, 0) - r(0, 1)) / s;
    x = (r(0, 2) + r(2, 0)) / s;
    y = (r(1, 2) + r(2, 1)) / s;
    z = 0.25 * s;
  }
  if (w < 0.0) {
    w = -w;
    x = -x;
    y = -y;
    z = -z;
  }
  Eigen::Quaterniond q(w, x, y, z);
  q.normalize();
  return q;
}

Eigen::Matrix<double, 3, 4> quaternion_error_matrix(const Eigen::Quaterniond& d) {
  // Delta p = w_d p - w p_d - p_d^x p  (eq. 4.45), i.e. the vector part of conj(xi_d) * xi.
  Eigen::Matrix<double, 3, 4> m;
  m << -d.x(), d.w(), d.z(), -d.y(),  //
      -d.y(), -d.z(), d.w(), d.x(),   //
      -d.z(), d.y(), -d.x(), d.w();
  return m;
}

Eigen::Vector3d quaternion_error(const Eigen::Quaterniond& desired,
                                 const Eigen::Quaterniond& current) {
  return quaternion_error_matrix(desired) * wxyz(current);
}

Eigen::Vector3d angular_error(const Eigen::Quaterniond& desired,
                              const Eigen::Quaterniond& current) {
  Eigen::Quaterniond dq = desired * current.conjugate();
  if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
  return 2.0 * dq.vec();
}

Eigen::Quaterniond quaternion_from_wxyz(const std::array<double, 4>& v) {
  Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
  if (!q.coeffs().allFinite() || q.norm() < 1e-9) return Eigen::Quaterniond::Identity();
  q.normalize();
  return q;
}

Eigen::Vector4d wxyz(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

Eigen::Matrix<double, 4, 3> quaternion_rate_matrix(const Eigen::Quaterniond& q) {
  // xi_dot = 1/2 [-p^T; w I - p^x] omega for omega in the world frame (the geometric Jacobian's
  // frame); see the header for the sign of the p^x term.
  const double w = q.w();
  const double x = q.x();
  const double y = q.y();
  const double z = q.z();
  Eigen::Matrix<double, 4, 3> m;
  m << -x, -y, -z,  //
      w, z, -y,     //
      -z, w, x,     //
      y, -x, w;
  return m;
}

Eigen::Isometry3d pose_from_xyz_rpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = xyz;
  return t;
}

Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& r) {
  // R = Rz(yaw) Ry(pitch) Rx(roll); at pitch = +-pi/2 only roll -+ yaw is defined: yaw = 0.
  const double cp = std::hypot(r(0, 0), r(1, 0));
  const double pitch = std::atan2(-r(2, 0), cp);
  if (cp < 1e-12) {
    return {std::atan2(-r(1, 2), r(1, 1)), pitch, 0.0};
  }
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

}  // namespace sai::math
