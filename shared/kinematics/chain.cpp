#include "shared/kinematics/chain.hpp"

#include <cassert>
#include <charconv>
#include <cmath>
#include <numbers>
#include <string_view>

#include "shared/math/quaternion.hpp"

namespace sai::kinematics {
namespace {

bool finite(const Eigen::Isometry3d& t) { return t.matrix().allFinite(); }

bool is_rotation(const Eigen::Matrix3d& r) {
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
         std::abs(r.determinant() - 1.0) < 1e-6;
}

std::string check_transform(const Eigen::Isometry3d& t, const std::string& what) {
  if (!finite(t)) return what + " has a non-finite entry";
  if (!is_rotation(t.linear())) return what + " rotation is not orthonormal with det +1";
  return {};
}

Eigen::Isometry3d rot_x(double a) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return t;
}
Eigen::Isometry3d rot_z(double a) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return t;
}
Eigen::Isometry3d trans(double x, double y, double z) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

Result<std::vector<JointSpec>> check_rows(std::span<const DhRow> rows, const char* convention) {
  if (rows.empty() || rows.size() > static_cast<size_t>(kMaxDof)) {
    return make_error(ErrorCode::kInvalidArgument,
                      std::string(convention) + " chain: " + std::to_string(rows.size()) +
                          " joints, expected 1.." + std::to_string(kMaxDof));
  }
  for (size_t i = 0; i < rows.size(); ++i) {
    const DhRow& r = rows[i];
    if (!std::isfinite(r.theta_offset) || !std::isfinite(r.d) || !std::isfinite(r.a) ||
        !std::isfinite(r.alpha)) {
      return make_error(ErrorCode::kInvalidArgument, std::string(convention) + " chain: row " +
                                                         std::to_string(i) + " ('" + r.name +
                                                         "') has a non-finite parameter");
    }
  }
  return std::vector<JointSpec>(rows.size());
}

// Shortest text for URDF: 12 significant digits, tiny values and -0 written as 0.
void append_number(std::string& out, double v) {
  if (std::abs(v) < 1e-12) v = 0.0;
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, 12);
  out.append(buf, res.ptr);
}

void append_vec(std::string& out, const Eigen::Vector3d& v) {
  append_number(out, v.x());
  out += ' ';
  append_number(out, v.y());
  out += ' ';
  append_number(out, v.z());
}

void append_origin(std::string& out, const Eigen::Isometry3d& t, std::string_view indent) {
  out += indent;
  out += "<origin xyz=\"";
  append_vec(out, t.translation());
  out += "\" rpy=\"";
  // A half turn comes out as +-pi depending on rounding noise; always write +pi.
  Eigen::Vector3d rpy = math::rpy_from_rotation(t.linear());
  for (double& a : rpy) {
    if (std::abs(a + std::numbers::pi) < 1e-9) a = std::numbers::pi;
  }
  append_vec(out, rpy);
  out += "\"/>\n";
}

void append_link(std::string& out, const std::string& name, const std::string& extra) {
  if (extra.empty()) {
    out += "  <link name=\"" + name + "\"/>\n";
  } else {
    out += "  <link name=\"" + name + "\">\n" + extra + "  </link>\n";
  }
}

void append_fixed(std::string& out, const std::string& name, const std::string& parent,
                  const std::string& child, const Eigen::Isometry3d& origin) {
  out += "  <joint name=\"" + name + "\" type=\"fixed\">\n";
  out += "    <parent link=\"" + parent + "\"/>\n";
  out += "    <child link=\"" + child + "\"/>\n";
  append_origin(out, origin, "    ");
  out += "  </joint>\n";
}

}  // namespace

Result<Chain> Chain::from_dh(std::span<const DhRow> rows, const Eigen::Isometry3d& base,
                             const Eigen::Isometry3d& tool) {
  auto joints = check_rows(rows, "DH");
  if (!joints) return std::unexpected(joints.error());
  for (size_t i = 0; i < rows.size(); ++i) {
    const DhRow& r = rows[i];
    JointSpec& j = (*joints)[i];
    j.name = r.name;
    j.type = r.type;
    j.pre = Eigen::Isometry3d::Identity();
    j.axis = Eigen::Vector3d::UnitZ();
    j.post = rot_z(r.theta_offset) * trans(0, 0, r.d) * trans(r.a, 0, 0) * rot_x(r.alpha);
  }
  return from_joints(std::move(*joints), base, tool);
}

Result<Chain> Chain::from_modified_dh(std::span<const DhRow> rows, const Eigen::Isometry3d& base,
                                      const Eigen::Isometry3d& tool) {
  auto joints = check_rows(rows, "modified DH");
  if (!joints) return std::unexpected(joints.error());
  for (size_t i = 0; i < rows.size(); ++i) {
    const DhRow& r = rows[i];
    JointSpec& j = (*joints)[i];
    j.name = r.name;
    j.type = r.type;
    j.pre = rot_x(r.alpha) * trans(r.a, 0, 0);
    j.axis = Eigen::Vector3d::UnitZ();
    j.post = rot_z(r.theta_offset) * trans(0, 0, r.d);
  }
  return from_joints(std::move(*joints), base, tool);
}

Result<Chain> Chain::from_joints(std::vector<JointSpec> joints, const Eigen::Isometry3d& base,
                                 const Eigen::Isometry3d& tool) {
  if (joints.empty() || joints.size() > static_cast<size_t>(kMaxDof)) {
    return make_error(ErrorCode::kInvalidArgument, "chain has " + std::to_string(joints.size()) +
                                                       " movable joints; supported are 1.." +
                                                       std::to_string(kMaxDof));
  }
  if (auto e = check_transform(base, "base transform"); !e.empty()) {
    return make_error(ErrorCode::kInvalidArgument, e);
  }
  if (auto e = check_transform(tool, "tool transform"); !e.empty()) {
    return make_error(ErrorCode::kInvalidArgument, e);
  }
  Chain c;
  c.flags_.resize(joints.size());
  for (size_t i = 0; i < joints.size(); ++i) {
    const JointSpec& j = joints[i];
    const std::string label = "joint " + std::to_string(i + 1) + " ('" + j.name + "')";
    if (auto e = check_transform(j.pre, label + " pre transform"); !e.empty()) {
      return make_error(ErrorCode::kInvalidArgument, e);
    }
    if (auto e = check_transform(j.post, label + " post transform"); !e.empty()) {
      return make_error(ErrorCode::kInvalidArgument, e);
    }
    if (!j.axis.allFinite() || std::abs(j.axis.norm() - 1.0) > 1e-9) {
      return make_error(ErrorCode::kInvalidArgument,
                        label + " axis must be a finite unit vector (norm " +
                            std::to_string(j.axis.norm()) + "); normalise it");
    }
    c.flags_[i].pre_identity = j.pre.matrix().isIdentity(0.0);
    c.flags_[i].post_identity = j.post.matrix().isIdentity(0.0);
    c.flags_[i].axis_z = j.axis.x() == 0.0 && j.axis.y() == 0.0 && j.axis.z() == 1.0;
  }
  c.joints_ = std::move(joints);
  c.base_ = base;
  c.tool_ = tool;
  return c;
}

void Chain::forward(std::span<const double> q, ChainState& out) const {
  const int n = dof();
  assert(static_cast<int>(q.size()) == n);
  out.dof = n;
  Eigen::Isometry3d t = base_;
  out.link[0] = t;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<size_t>(i);
    const JointSpec& js = joints_[k];
    const JointFlags& f = flags_[k];
    if (!f.pre_identity) t = t * js.pre;
    out.axis_world[k] = t.linear() * js.axis;
    out.origin_world[k] = t.translation();
    if (js.type == JointType::kRevolute) {
      if (f.axis_z) {
        const double c = std::cos(q[k]);
        const double s = std::sin(q[k]);
        const Eigen::Vector3d x = t.linear().col(0);
        const Eigen::Vector3d y = t.linear().col(1);
        t.linear().col(0) = c * x + s * y;
        t.linear().col(1) = c * y - s * x;
      } else {
        t.linear() = t.linear() * Eigen::AngleAxisd(q[k], js.axis).toRotationMatrix();
      }
    } else {
      t.translation() += out.axis_world[k] * q[k];
    }
    if (!f.post_identity) t = t * js.post;
    out.link[k + 1] = t;
  }
  out.ee = t * tool_;
}

void Chain::point_jacobian(const ChainState& s, int link, const Eigen::Vector3d& p_world,
                           Jacobian6& j) const {
  const int n = dof();
  j.resize(6, n);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<size_t>(i);
    if (i >= link) {
      j.col(i).setZero();
    } else if (joints_[k].type == JointType::kRevolute) {
      const Eigen::Vector3d& z = s.axis_world[k];
      j.col(i).head<3>() = z.cross(p_world - s.origin_world[k]);
      j.col(i).tail<3>() = z;
    } else {
      j.col(i).head<3>() = s.axis_world[k];
      j.col(i).tail<3>().setZero();
    }
  }
}

void Chain::ee_jacobian(const ChainState& s, Jacobian6& j) const {
  point_jacobian(s, dof(), s.ee.translation(), j);
}

void Chain::position_jacobian(const ChainState& s, int link, const Eigen::Vector3d& p_world,
                              Jacobian3& j) const {
  const int n = dof();
  j.resize(3, n);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<size_t>(i);
    if (i >= link) {
      j.col(i).setZero();
    } else if (joints_[k].type == JointType::kRevolute) {
      j.col(i) = s.axis_world[k].cross(p_world - s.origin_world[k]);
    } else {
      j.col(i) = s.axis_world[k];
    }
  }
}

void Chain::quaternion_jacobian(const Eigen::Quaterniond& xi, const Jacobian6& j,
                                JacobianQuat& jq) {
  jq.resize(4, j.cols());
  jq.noalias() = 0.5 * math::quaternion_rate_matrix(xi) * j.bottomRows<3>();
}

std::string Chain::to_urdf(const std::string& robot_name, const std::string& prefix) const {
  return to_urdf(robot_name, prefix, {}, {});
}

std::string Chain::to_urdf(const std::string& robot_name, const std::string& prefix,
                           std::span<const UrdfJointLimit> limits,
                           std::span<const std::string> link_extras) const {
  auto link_name = [&](int i) { return prefix + "link_" + std::to_string(i); };
  auto extra = [&](int i) {
    return static_cast<size_t>(i) < link_extras.size() ? link_extras[static_cast<size_t>(i)]
                                                       : std::string();
  };
  std::string out;
  out.reserve(4096);
  out += "<?xml version=\"1.0\"?>\n";
  out +=
      "<!-- Generated by sai::kinematics::Chain::to_urdf from the robot YAML; do not edit. -->\n";
  out += "<robot name=\"" + robot_name + "\">\n";
  append_link(out, link_name(0), extra(0));
  for (int i = 0; i < dof(); ++i) {
    const auto k = static_cast<size_t>(i);
    const JointSpec& js = joints_[k];
    const std::string jname =
        prefix + (js.name.empty() ? "joint_" + std::to_string(i + 1) : js.name);
    const bool post = !flags_[k].post_identity;
    const std::string child = post ? link_name(i + 1) + "_motion" : link_name(i + 1);
    const UrdfJointLimit lim = k < limits.size() ? limits[k] : UrdfJointLimit{};
    const bool prismatic = js.type == JointType::kPrismatic;
    const char* type = prismatic ? "prismatic" : (lim.continuous ? "continuous" : "revolute");
    out += "  <joint name=\"" + jname + "\" type=\"" + type + "\">\n";
    out += "    <parent link=\"" + link_name(i) + "\"/>\n";
    out += "    <child link=\"" + child + "\"/>\n";
    append_origin(out, js.pre, "    ");
    out += "    <axis xyz=\"";
    append_vec(out, js.axis);
    out += "\"/>\n";
    if (prismatic || !lim.continuous) {
      const bool unlimited = prismatic && lim.continuous;
      out += "    <limit lower=\"";
      append_number(out, unlimited ? -1e3 : lim.lower);
      out += "\" upper=\"";
      append_number(out, unlimited ? 1e3 : lim.upper);
      out += "\" effort=\"";
      append_number(out, lim.effort);
      out += "\" velocity=\"";
      append_number(out, lim.velocity);
      out += "\"/>\n";
    } else {
      out += "    <limit effort=\"";
      append_number(out, lim.effort);
      out += "\" velocity=\"";
      append_number(out, lim.velocity);
      out += "\"/>\n";
    }
    out += "  </joint>\n";
    if (post) {
      append_link(out, child, "");
      append_fixed(out, jname + "_post", child, link_name(i + 1), js.post);
    }
    append_link(out, link_name(i + 1), extra(i + 1));
  }
  append_fixed(out, prefix + "ee_joint", link_name(dof()), prefix + "ee", tool_);
  append_link(out, prefix + "ee", "");
  out += "</robot>\n";
  return out;
}

}  // namespace sai::kinematics
