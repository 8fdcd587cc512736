// Chain::from_urdf_*: liburdfdom parses the XML; we walk tip -> base and fold fixed joints.
#include <fstream>
#include <sstream>

#include <urdf_parser/urdf_parser.h>

#include "shared/kinematics/chain.hpp"

namespace sai::kinematics {
namespace {

Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  Eigen::Quaterniond q(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z);
  t.linear() = q.normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return t;
}

std::string link_list(const urdf::ModelInterface& model) {
  std::string names;
  size_t count = 0;
  for (const auto& [name, link] : model.links_) {
    if (count++ == 12) {
      names += ", ...";
      break;
    }
    names += (names.empty() ? "" : ", ") + name;
  }
  return names;
}

}  // namespace

Result<Chain> Chain::from_urdf_string(const std::string& xml, const std::string& base_link,
                                      const std::string& tip_link, const std::string& source) {
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    return make_error(ErrorCode::kParse, source + ": not a valid URDF: " + e.what());
  }
  if (!model) {
    return make_error(ErrorCode::kParse,
                      source +
                          ": not a valid URDF (liburdfdom rejected it; see its message "
                          "above for the element)");
  }
  auto base = model->getLink(base_link);
  if (!base) {
    return make_error(ErrorCode::kNotFound, source + ": base_link '" + base_link +
                                                "' not found (links: " + link_list(*model) + ")");
  }
  auto tip = model->getLink(tip_link);
  if (!tip) {
    return make_error(ErrorCode::kNotFound, source + ": tip_link '" + tip_link +
                                                "' not found (links: " + link_list(*model) + ")");
  }
  // Joints from tip up to base, then reversed.
  std::vector<urdf::JointConstSharedPtr> path;
  for (auto link = tip; link != base;) {
    auto parent = link->getParent();
    if (!parent || !link->parent_joint) {
      return make_error(ErrorCode::kInvalidArgument, source + ": tip_link '" + tip_link +
                                                         "' is not below base_link '" + base_link +
                                                         "' in the link tree");
    }
    path.push_back(link->parent_joint);
    link = parent;
  }
  std::vector<JointSpec> joints;
  Eigen::Isometry3d acc = Eigen::Isometry3d::Identity();
  for (auto it = path.rbegin(); it != path.rend(); ++it) {
    const urdf::Joint& uj = **it;
    const Eigen::Isometry3d origin = to_isometry(uj.parent_to_joint_origin_transform);
    if (uj.type == urdf::Joint::FIXED) {
      acc = acc * origin;
      continue;
    }
    JointSpec js;
    js.name = uj.name;
    if (uj.type == urdf::Joint::REVOLUTE || uj.type == urdf::Joint::CONTINUOUS) {
      js.type = JointType::kRevolute;
    } else if (uj.type == urdf::Joint::PRISMATIC) {
      js.type = JointType::kPrismatic;
    } else {
      return make_error(ErrorCode::kUnsupported,
                        source + ": joint '" + uj.name +
                            "' is floating/planar; only revolute, continuous, prismatic and "
                            "fixed joints are supported in a chain");
    }
    const Eigen::Vector3d axis(uj.axis.x, uj.axis.y, uj.axis.z);
    if (!axis.allFinite() || axis.norm() < 1e-9) {
      return make_error(ErrorCode::kInvalidArgument,
                        source + ": joint '" + uj.name + "' has a zero or non-finite axis");
    }
    js.axis = axis.normalized();
    js.pre = acc * origin;
    acc = Eigen::Isometry3d::Identity();
    joints.push_back(std::move(js));
  }
  if (joints.empty()) {
    return make_error(ErrorCode::kInvalidArgument, source + ": no movable joint between '" +
                                                       base_link + "' and '" + tip_link + "'");
  }
  auto chain = from_joints(std::move(joints), Eigen::Isometry3d::Identity(), acc);
  if (!chain) {
    return make_error(chain.error().code, source + ": " + chain.error().message);
  }
  return chain;
}

Result<Chain> Chain::from_urdf_file(const std::filesystem::path& path, const std::string& base_link,
                                    const std::string& tip_link) {
  std::ifstream in(path);
  if (!in) {
    return make_error(ErrorCode::kNotFound,
                      path.string() +
                          ": cannot open URDF file (check the path; relative paths "
                          "are relative to the file that names them)");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return from_urdf_string(ss.str(), base_link, tip_link, path.string());
}

}  // namespace sai::kinematics
