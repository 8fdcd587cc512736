// Serial kinematic chains built from standard DH (distal, Table 4.1), modified DH (proximal,
// Craig; Table 4.6) or URDF (liburdfdom; revolute, continuous, prismatic and fixed joints).
//
// Every joint i is modelled as   T_{i-1,i}(q_i) = pre_i * motion_i(q_i) * post_i
// where motion_i is a rotation about / translation along the unit `axis` (expressed in the frame
// after pre_i). Standard DH: pre = I, axis = z, post = Rz(theta_offset) Tz(d) Tx(a) Rx(alpha).
// Modified DH: pre = Rx(alpha_{i-1}) Tx(a_{i-1}), axis = z, post = Rz(theta_offset) Tz(d).
// URDF: pre = joint origin (fixed joints folded in), axis = joint axis, post = I.
//
// Promise: after construction no function here allocates; state lives in fixed-capacity Eigen
// storage (at most kMaxDof joints).
#pragma once

#include <array>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "shared/error.hpp"

namespace sai::kinematics {

inline constexpr int kMaxDof = 8;

using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxDof, 1>;
using Jacobian6 = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, kMaxDof>;
using Jacobian3 = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, kMaxDof>;
using JacobianQuat = Eigen::Matrix<double, 4, Eigen::Dynamic, Eigen::ColMajor, 4, kMaxDof>;

enum class JointType { kRevolute, kPrismatic };

struct JointSpec {
  std::string name;
  JointType type = JointType::kRevolute;
  Eigen::Isometry3d pre = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  Eigen::Isometry3d post = Eigen::Isometry3d::Identity();
};

// One row of a DH table. For standard DH, a and alpha belong to this joint (a_i, alpha_i);
// for modified DH they are the previous link's (a_{i-1}, alpha_{i-1}) as in Table 4.6.
struct DhRow {
  std::string name;
  double theta_offset = 0.0;
  double d = 0.0;
  double a = 0.0;
  double alpha = 0.0;
  JointType type = JointType::kRevolute;  // prismatic: q is added to d
};

// Joint limits written into generated URDF (<limit>); continuous revolute joints get none.
struct UrdfJointLimit {
  bool continuous = true;
  double lower = 0.0;
  double upper = 0.0;
  double velocity = 1.0;
  double effort = 100.0;
};

// Forward-kinematics result, preallocated; reuse one per thread.
struct ChainState {
  int dof = 0;
  // link[0] is the chain base in the world; link[i] (1..dof) the frame after joint i.
  std::array<Eigen::Isometry3d, kMaxDof + 1> link;
  // Joint i's axis and a point on it, in the world (the frame after pre_i).
  std::array<Eigen::Vector3d, kMaxDof> axis_world;
  std::array<Eigen::Vector3d, kMaxDof> origin_world;
  // End effector (tool frame) = link[dof] * tool.
  Eigen::Isometry3d ee = Eigen::Isometry3d::Identity();
};

class Chain {
 public:
  Chain() = default;

  static Result<Chain> from_dh(std::span<const DhRow> rows, const Eigen::Isometry3d& base,
                               const Eigen::Isometry3d& tool);
  static Result<Chain> from_modified_dh(std::span<const DhRow> rows, const Eigen::Isometry3d& base,
                                        const Eigen::Isometry3d& tool);
  // Chain from base_link to tip_link; fixed joints are folded into the next joint's pre (or the
  // tool). `source` names the file in error messages.
  static Result<Chain> from_urdf_string(const std::string& xml, const std::string& base_link,
                                        const std::string& tip_link,
                                        const std::string& source = "<urdf>");
  static Result<Chain> from_urdf_file(const std::filesystem::path& path,
                                      const std::string& base_link, const std::string& tip_link);
  // Generic constructor (validates finiteness and unit axes).
  static Result<Chain> from_joints(std::vector<JointSpec> joints, const Eigen::Isometry3d& base,
                                   const Eigen::Isometry3d& tool);

  int dof() const { return static_cast<int>(joints_.size()); }
  const JointSpec& joint(int i) const { return joints_[static_cast<size_t>(i)]; }
  const Eigen::Isometry3d& base() const { return base_; }
  const Eigen::Isometry3d& tool() const { return tool_; }
  void set_base(const Eigen::Isometry3d& base) { base_ = base; }

  // URDF text of this chain: links "<prefix>link_0" .. "<prefix>link_<dof>" and
  // "<prefix>ee"; the base transform is not included (link_0 is the chain base).
  std::string to_urdf(const std::string& robot_name, const std::string& prefix = "") const;
  // As above with per-joint limits (size dof, or empty: revolute -> continuous) and, per link
  // frame 0..dof, extra XML placed inside that <link> element (e.g. <collision>; size dof + 1 or
  // empty). A joint whose post is not the identity becomes a movable joint to the intermediate
  // link "<prefix>link_<i>_motion" plus a fixed joint "<joint>_post" to "<prefix>link_<i>".
  // Numbers are written with 12 significant digits.
  std::string to_urdf(const std::string& robot_name, const std::string& prefix,
                      std::span<const UrdfJointLimit> limits,
                      std::span<const std::string> link_extras) const;

  // FK of every link frame. q.size() must be dof().
  void forward(std::span<const double> q, ChainState& out) const;

  // Geometric Jacobian (eq. 4.39, rows v then omega, world frame) of the point p_world rigidly
  // attached to link `link` (0..dof): columns of joints after `link` are zero.
  void point_jacobian(const ChainState& s, int link, const Eigen::Vector3d& p_world,
                      Jacobian6& j) const;
  // Geometric Jacobian of the end effector (tool frame origin).
  void ee_jacobian(const ChainState& s, Jacobian6& j) const;
  // Position Jacobian (3 x dof) of a point on a link, as needed by eq. 4.60.
  void position_jacobian(const ChainState& s, int link, const Eigen::Vector3d& p_world,
                         Jacobian3& j) const;
  // Quaternion-rate Jacobian (eq. 4.41): J_xi = 1/2 M(xi) J_omega, rows [w, x, y, z].
  static void quaternion_jacobian(const Eigen::Quaterniond& xi, const Jacobian6& j,
                                  JacobianQuat& jq);

 private:
  struct JointFlags {
    bool pre_identity = false;
    bool post_identity = false;
    bool axis_z = false;
  };
  std::vector<JointSpec> joints_;
  std::vector<JointFlags> flags_;  // fast paths for forward(), derived from joints_
  Eigen::Isometry3d base_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d tool_ = Eigen::Isometry3d::Identity();
};

}  // namespace sai::kinematics
