// Rotation helpers used by kinematics and the planner: Shepperd's quaternion from a rotation
// matrix (Shepperd 1978, [88]), the quaternion error of eq. 4.45-4.47, skew matrices.
// Quaternions are Eigen::Quaterniond, i.e. xi = [w, x, y, z] in the paper's notation.
// All functions are allocation-free.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace sai::math {

// v^x such that skew(v) * u == v.cross(u).
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

// Shepperd's method: picks the numerically largest of w, x, y, z to divide by; the result is
// unit length and has w >= 0 (the hemisphere is canonical).
Eigen::Quaterniond quaternion_from_rotation(const Eigen::Matrix3d& r);

// Pi_d of eq. 4.46: 3x4 matrix built from the desired quaternion xi_d so that
// Pi_d * [w, x, y, z]^T = Delta p, the vector part of the relative rotation (eq. 4.45):
//   Delta p = w_d p - w p_d - p_d^x p = vec(conj(xi_d) * xi).
// Note: the matrix printed in eq. 4.46 has the opposite sign on the p_d^x terms (it is
// vec(xi * conj(xi_d))); we follow eq. 4.45. Both vanish exactly when the orientations agree.
Eigen::Matrix<double, 3, 4> quaternion_error_matrix(const Eigen::Quaterniond& desired);

// Delta p = Pi_d * xi (eq. 4.46); zero if and only if the two orientations coincide
// (for quaternions in the same hemisphere).
Eigen::Vector3d quaternion_error(const Eigen::Quaterniond& desired,
                                 const Eigen::Quaterniond& current);

// World-frame orientation error for resolved-rate control and IK: 2 vec(xi_d conj(xi)) of the
// shorter rotation (sign chosen so the scalar part is >= 0), ~ the rotation vector from current to
// desired for small errors. Equals -2 sgn(w) R_d quaternion_error(desired, current), with w the
// relative rotation's scalar part (tests/unit/test_quaternion.cpp).
Eigen::Vector3d angular_error(const Eigen::Quaterniond& desired, const Eigen::Quaterniond& current);

// A goal's orientation [w, x, y, z] as a unit quaternion: normalised; the identity when it is not
// finite or its norm is below 1e-9 (no orientation given).
Eigen::Quaterniond quaternion_from_wxyz(const std::array<double, 4>& wxyz);

// [w, x, y, z] as a 4-vector, the paper's xi.
Eigen::Vector4d wxyz(const Eigen::Quaterniond& q);

// M(xi) of eq. 4.41 (4x3): xi_dot = 1/2 * M(xi) * omega, omega in the world frame (as in the
// geometric Jacobian): M = [-p^T; w I - p^x]. Eq. 4.40/4.41 print +p^x, which holds for omega in
// the body frame; with Eigen's (Hamilton, active) quaternions and world-frame omega the sign is
// minus (checked against finite differences in tests/unit/test_kinematics.cpp).
Eigen::Matrix<double, 4, 3> quaternion_rate_matrix(const Eigen::Quaterniond& q);

// Homogeneous transform from translation and roll-pitch-yaw (URDF convention:
// R = Rz(yaw) Ry(pitch) Rx(roll), eq. 4.29).
Eigen::Isometry3d pose_from_xyz_rpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy);
// Inverse of the above: [roll, pitch, yaw] with pitch in [-pi/2, pi/2]; yaw = 0 at gimbal lock.
Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& r);

}  // namespace sai::math
