#include "shared/robot/robot_model.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <set>

#include "shared/config/yaml_util.hpp"
#include "shared/io/atomic_file.hpp"
#include "shared/math/quaternion.hpp"

namespace sai::robot {
namespace {

using config::Node;
namespace fs = std::filesystem;

// Assign `*expr` to a new variable `var`, or return its error.
#define SAI_TRY(var, expr)                                         \
  auto var##_result = (expr);                                      \
  if (!var##_result) return std::unexpected(var##_result.error()); \
  auto var = std::move(*var##_result)

// Return the error of a Result<void>-like expression.
#define SAI_CHECK(expr)                                \
  do {                                                 \
    if (auto check_result_ = (expr); !check_result_) { \
      return std::unexpected(check_result_.error());   \
    }                                                  \
  } while (false)

constexpr int kMaxIncludeDepth = 4;

std::unexpected<Error> invalid(const Node& n, const std::string& what) {
  return std::unexpected(n.error(ErrorCode::kInvalidArgument, what));
}

std::string num(double v) {
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, 12);
  return std::string(buf, res.ptr);
}

Result<double> get_double(const Node& n, const std::string& key) { return n.required_double(key); }

Result<Eigen::Vector3d> get_vec3(const Node& n, const std::string& key, bool required) {
  if (!required && !n.has(key)) return Eigen::Vector3d::Zero();
  return n.required_vec3(key);
}

// {xyz: [x, y, z], rpy: [r, p, y]} (both optional, default zero); absent pose = identity.
Result<Eigen::Isometry3d> parse_pose(const Node& parent, const std::string& key) {
  if (!parent.has(key)) return Eigen::Isometry3d::Identity();
  SAI_TRY(n, parent.child(key));
  SAI_CHECK(n.expect_keys({"xyz", "rpy"}));
  SAI_TRY(xyz, get_vec3(n, "xyz", false));
  SAI_TRY(rpy, get_vec3(n, "rpy", false));
  return math::pose_from_xyz_rpy(xyz, rpy);
}

Result<std::vector<kinematics::DhRow>> parse_dh_rows(const Node& joints) {
  if (!joints.is_sequence() || joints.size() == 0 ||
      joints.size() > static_cast<size_t>(kinematics::kMaxDof)) {
    return invalid(joints,
                   "expected a list of 1.." + std::to_string(kinematics::kMaxDof) + " joints");
  }
  std::vector<kinematics::DhRow> rows;
  for (size_t i = 0; i < joints.size(); ++i) {
    SAI_TRY(j, joints.at(i));
    SAI_CHECK(j.expect_keys({"name", "theta_offset", "d", "a", "alpha", "type"}));
    kinematics::DhRow r;
    SAI_TRY(name, j.get_string("name", "joint_" + std::to_string(i + 1)));
    r.name = name;
    SAI_TRY(theta, get_double(j, "theta_offset"));
    SAI_TRY(d, get_double(j, "d"));
    SAI_TRY(a, get_double(j, "a"));
    SAI_TRY(alpha, get_double(j, "alpha"));
    r.theta_offset = theta;
    r.d = d;
    r.a = a;
    r.alpha = alpha;
    SAI_TRY(type, j.get_string("type", "revolute"));
    if (type == "revolute") {
      r.type = kinematics::JointType::kRevolute;
    } else if (type == "prismatic") {
      r.type = kinematics::JointType::kPrismatic;
    } else {
      SAI_TRY(tn, j.child("type"));
      return invalid(tn, "unknown joint type '" + type + "' (expected revolute or prismatic)");
    }
    rows.push_back(r);
  }
  return rows;
}

Result<kinematics::Chain> parse_kinematics(const Node& arm, const fs::path& dir,
                                           const Eigen::Isometry3d& base,
                                           const Eigen::Isometry3d& tool,
                                           std::optional<fs::path>& urdf_file) {
  SAI_TRY(kin, arm.child("kinematics"));
  SAI_CHECK(kin.expect_keys({"convention", "joints", "urdf"}));
  SAI_TRY(conv_node, kin.child("convention"));
  SAI_TRY(conv, conv_node.as_string());
  if (conv == "dh" || conv == "modified_dh") {
    SAI_TRY(joints, kin.child("joints"));
    SAI_TRY(rows, parse_dh_rows(joints));
    auto chain = conv == "dh" ? kinematics::Chain::from_dh(rows, base, tool)
                              : kinematics::Chain::from_modified_dh(rows, base, tool);
    if (!chain) return std::unexpected(kin.error(chain.error().code, chain.error().message));
    return chain;
  }
  if (conv == "urdf") {
    SAI_TRY(u, kin.child("urdf"));
    SAI_CHECK(u.expect_keys({"file", "base_link", "tip_link"}));
    SAI_TRY(file, u.required_string("file"));
    SAI_TRY(base_link, u.required_string("base_link"));
    SAI_TRY(tip_link, u.required_string("tip_link"));
    const fs::path path = (dir / file).lexically_normal();
    auto chain = kinematics::Chain::from_urdf_file(path, base_link, tip_link);
    if (!chain) {
      return std::unexpected(u.error(chain.error().code, chain.error().message));
    }
    std::vector<kinematics::JointSpec> js;
    for (int i = 0; i < chain->dof(); ++i) js.push_back(chain->joint(i));
    auto full = kinematics::Chain::from_joints(std::move(js), base, chain->tool() * tool);
    if (!full) return std::unexpected(u.error(full.error().code, full.error().message));
    if (!urdf_file) urdf_file = path;
    return full;
  }
  return invalid(conv_node, "unknown convention '" + conv + "' (expected dh, modified_dh or urdf)");
}

Result<std::vector<JointLimits>> parse_limits(const Node& arm, int dof) {
  SAI_TRY(list, arm.child("limits"));
  if (!list.is_sequence() || list.size() != static_cast<size_t>(dof)) {
    return invalid(list, "expected a list of " + std::to_string(dof) +
                             " joint limits (one per joint), got " +
                             (list.is_sequence() ? std::to_string(list.size()) : "no list"));
  }
  std::vector<JointLimits> out;
  for (size_t i = 0; i < list.size(); ++i) {
    SAI_TRY(n, list.at(i));
    SAI_CHECK(n.expect_keys({"continuous", "pos_min", "pos_max", "vel", "acc", "jerk", "effort"}));
    JointLimits l;
    SAI_TRY(continuous, n.get_bool("continuous", false));
    l.continuous = continuous;
    if (continuous) {
      if (n.has("pos_min") || n.has("pos_max")) {
        return invalid(n,
                       "a continuous joint has no position limits; remove pos_min/pos_max "
                       "or set continuous: false");
      }
    } else {
      SAI_TRY(lo, get_double(n, "pos_min"));
      SAI_TRY(hi, get_double(n, "pos_max"));
      if (!(lo < hi)) {
        return invalid(n, "pos_min (" + num(lo) + ") must be less than pos_max (" + num(hi) + ")");
      }
      l.pos_min = lo;
      l.pos_max = hi;
    }
    for (const char* key : {"vel", "acc", "jerk"}) {
      SAI_TRY(v, get_double(n, key));
      if (!(v > 0.0)) {
        SAI_TRY(c, n.child(key));
        return invalid(c, "must be > 0, got " + num(v));
      }
      (key[0] == 'v' ? l.vel_max : key[0] == 'a' ? l.acc_max : l.jerk_max) = v;
    }
    SAI_TRY(effort, n.get_double("effort", 0.0));
    if (effort < 0.0) return invalid(n, "effort must be >= 0, got " + num(effort));
    l.effort_max = effort;
    out.push_back(l);
  }
  return out;
}

Result<std::vector<double>> parse_home(const Node& home_node, const std::vector<JointLimits>& lim) {
  SAI_TRY(home, home_node.as_doubles());
  if (home.size() != lim.size()) {
    return invalid(home_node, "expected " + std::to_string(lim.size()) + " joint values, got " +
                                  std::to_string(home.size()));
  }
  for (size_t i = 0; i < home.size(); ++i) {
    if (!lim[i].continuous && (home[i] < lim[i].pos_min || home[i] > lim[i].pos_max)) {
      return invalid(home_node, "joint " + std::to_string(i + 1) + " home " + num(home[i]) +
                                    " is outside [" + num(lim[i].pos_min) + ", " +
                                    num(lim[i].pos_max) + "]");
    }
  }
  return home;
}

Result<std::vector<Capsule>> parse_capsules(const Node& arm, int dof) {
  std::vector<Capsule> out;
  if (!arm.has("capsules")) return out;
  SAI_TRY(list, arm.child("capsules"));
  if (!list.is_sequence()) return invalid(list, "expected a list of capsules");
  std::set<std::string> names;
  for (size_t i = 0; i < list.size(); ++i) {
    SAI_TRY(n, list.at(i));
    SAI_CHECK(n.expect_keys({"name", "link", "p0", "p1", "radius", "model"}));
    Capsule c;
    if (n.has("model")) {
      SAI_TRY(model_node, n.child("model"));
      SAI_TRY(model, model_node.as_string());
      if (model == "capsules") {
        c.use = CapsuleUse::kCapsulesOnly;
      } else if (model == "spheres") {
        c.use = CapsuleUse::kSpheresOnly;
      } else if (model != "both") {
        return invalid(model_node, "unknown model '" + model + "' (capsules, spheres or both)");
      }
    }
    SAI_TRY(name, n.required_string("name"));
    if (!names.insert(name).second) return invalid(n, "duplicate capsule name '" + name + "'");
    c.name = name;
    SAI_TRY(link_node, n.child("link"));
    SAI_TRY(link, link_node.as_int());
    if (link < 0 || link > dof) {
      return invalid(link_node, "link " + std::to_string(link) + " out of range 0.." +
                                    std::to_string(dof) + " (0 = arm base)");
    }
    c.link = link;
    SAI_TRY(p0, get_vec3(n, "p0", true));
    SAI_TRY(p1, get_vec3(n, "p1", true));
    c.p0 = p0;
    c.p1 = p1;
    SAI_TRY(r_node, n.child("radius"));
    SAI_TRY(r, r_node.as_double());
    if (!(r > 0.0)) return invalid(r_node, "radius must be > 0, got " + num(r));
    c.radius = r;
    out.push_back(c);
  }
  return out;
}

Result<int> parse_link(const Node& n, int dof) {
  SAI_TRY(link_node, n.child("link"));
  SAI_TRY(link, link_node.as_int());
  if (link < 0 || link > dof) {
    return invalid(link_node, "link " + std::to_string(link) + " out of range 0.." +
                                  std::to_string(dof) + " (0 = arm base)");
  }
  return link;
}

// A box's `xyz`/`rpy` pose and `size` edge lengths (all > 0), as hand boxes and scene boxes
// write them.
Result<void> parse_box_geometry(const Node& n, Eigen::Isometry3d& pose, Eigen::Vector3d& size) {
  SAI_TRY(xyz, get_vec3(n, "xyz", true));
  SAI_TRY(rpy, get_vec3(n, "rpy", false));
  pose = math::pose_from_xyz_rpy(xyz, rpy);
  SAI_TRY(size_node, n.child("size"));
  SAI_TRY(edges, size_node.as_vec3());
  if (!(edges.minCoeff() > 0.0)) {
    return invalid(size_node, "all edge lengths must be > 0, got [" + num(edges.x()) + ", " +
                                  num(edges.y()) + ", " + num(edges.z()) + "]");
  }
  size = edges;
  return {};
}

Result<std::vector<LinkBox>> parse_hand(const Node& arm, int dof) {
  std::vector<LinkBox> out;
  if (!arm.has("hand")) return out;
  SAI_TRY(list, arm.child("hand"));
  if (!list.is_sequence()) return invalid(list, "expected a list of boxes");
  std::set<std::string> names;
  for (size_t i = 0; i < list.size(); ++i) {
    SAI_TRY(n, list.at(i));
    SAI_CHECK(n.expect_keys({"name", "link", "xyz", "rpy", "size"}));
    LinkBox b;
    SAI_TRY(name, n.required_string("name"));
    if (!names.insert(name).second) return invalid(n, "duplicate hand box name '" + name + "'");
    b.name = name;
    SAI_TRY(link, parse_link(n, dof));
    b.link = link;
    SAI_CHECK(parse_box_geometry(n, b.pose, b.size));
    out.push_back(b);
  }
  return out;
}

// The sphere-set file named by `spheres:` (written by scripts/gen-spheres.py).
Result<std::vector<Sphere>> load_spheres(const fs::path& file, int dof) {
  SAI_TRY(root, Node::load_file(file));
  SAI_CHECK(root.expect_keys({"robot", "arm", "generator", "spheres"}));
  SAI_TRY(list, root.child("spheres"));
  if (!list.is_sequence() || list.size() == 0) {
    return invalid(list, "expected a non-empty list of spheres");
  }
  std::vector<Sphere> out;
  for (size_t i = 0; i < list.size(); ++i) {
    SAI_TRY(n, list.at(i));
    SAI_CHECK(n.expect_keys({"source", "link", "center", "radius"}));
    Sphere sp;
    SAI_TRY(source, n.required_string("source"));
    sp.source = source;
    SAI_TRY(link, parse_link(n, dof));
    sp.link = link;
    SAI_TRY(c, get_vec3(n, "center", true));
    sp.center = c;
    SAI_TRY(r_node, n.child("radius"));
    SAI_TRY(r, r_node.as_double());
    if (!(r > 0.0)) return invalid(r_node, "radius must be > 0, got " + num(r));
    sp.radius = r;
    out.push_back(sp);
  }
  return out;
}

Result<RobotModel> load_impl(const Node& root, const fs::path& source, int depth);

Result<RobotModel> load_file_impl(const fs::path& file, int depth) {
  SAI_TRY(root, Node::load_file(file));
  return load_impl(root, file, depth);
}

// `model: other.yaml` + name / base / home overrides: the first arm of that file.
Result<ArmModel> parse_included_arm(const Node& n, const fs::path& dir, int depth) {
  SAI_CHECK(n.expect_keys({"model", "name", "base", "home"}));
  SAI_TRY(model_node, n.child("model"));
  SAI_TRY(file, model_node.as_string());
  if (depth >= kMaxIncludeDepth) {
    return invalid(model_node, "models nested deeper than " + std::to_string(kMaxIncludeDepth) +
                                   " (an include cycle?)");
  }
  auto inc = load_file_impl((dir / file).lexically_normal(), depth + 1);
  if (!inc) {
    return std::unexpected(
        model_node.error(inc.error().code, "in model '" + file + "': " + inc.error().message));
  }
  ArmModel arm = std::move(inc->arms.front());
  SAI_TRY(name, n.required_string("name"));
  arm.name = name;
  if (n.has("base")) {
    SAI_TRY(base, parse_pose(n, "base"));
    arm.chain.set_base(base);
  }
  if (n.has("home")) {
    SAI_TRY(home_node, n.child("home"));
    SAI_TRY(home, parse_home(home_node, arm.limits));
    arm.home = home;
  }
  return arm;
}

// `self_collision: {margin_m: M, skip: [[a, b], ...]}`: link indices 0..dof, a != b, no
// duplicates; margin_m finite and in [0, 0.5] m.
Result<SelfCollision> parse_self_collision(const Node& n, int dof) {
  SelfCollision sc;
  if (!n.has("self_collision")) return sc;
  SAI_TRY(sec, n.child("self_collision"));
  if (!sec.is_map()) return invalid(sec, "expected a map {margin_m: M, skip: [[a, b], ...]}");
  SAI_CHECK(sec.expect_keys({"margin_m", "skip"}));
  SAI_TRY(margin_node, sec.child("margin_m"));
  SAI_TRY(margin, margin_node.as_double());
  if (!std::isfinite(margin) || margin < 0.0 || margin > 0.5) {
    return invalid(margin_node, "margin_m must be in [0, 0.5] m, got " + std::to_string(margin));
  }
  sc.margin_m = margin;
  if (sec.has("skip")) {
    SAI_TRY(list, sec.child("skip"));
    if (!list.is_sequence()) return invalid(list, "expected a list of link pairs [a, b]");
    for (size_t i = 0; i < list.size(); ++i) {
      SAI_TRY(pair, list.at(i));
      if (!pair.is_sequence() || pair.size() != 2) {
        return invalid(pair, "expected a link pair [a, b]");
      }
      int links[2] = {0, 0};
      for (size_t k = 0; k < 2; ++k) {
        SAI_TRY(ln, pair.at(k));
        SAI_TRY(v, ln.as_int());
        if (v < 0 || v > dof) {
          return invalid(ln, "link " + std::to_string(v) + " out of range 0.." +
                                 std::to_string(dof) + " (0 = arm base)");
        }
        links[k] = v;
      }
      if (links[0] == links[1]) return invalid(pair, "a link pair needs two different links");
      const std::pair<int, int> p{std::min(links[0], links[1]), std::max(links[0], links[1])};
      if (std::find(sc.skip.begin(), sc.skip.end(), p) != sc.skip.end()) {
        return invalid(pair, "duplicate link pair [" + std::to_string(p.first) + ", " +
                                 std::to_string(p.second) + "]");
      }
      sc.skip.push_back(p);
    }
  }
  sc.enabled = true;
  return sc;
}

Result<ArmModel> parse_arm(const Node& n, const fs::path& dir, int depth) {
  if (n.has("model")) return parse_included_arm(n, dir, depth);
  SAI_CHECK(n.expect_keys({"name", "base", "tool", "kinematics", "limits", "home", "capsules",
                           "urdf", "hand", "spheres", "collision_model", "self_collision"}));
  ArmModel arm;
  SAI_TRY(name, n.required_string("name"));
  arm.name = name;
  SAI_TRY(base, parse_pose(n, "base"));
  SAI_TRY(tool, parse_pose(n, "tool"));
  if (n.has("urdf")) {
    SAI_TRY(u, n.required_string("urdf"));
    arm.urdf = (dir / u).lexically_normal();
  }
  SAI_TRY(chain, parse_kinematics(n, dir, base, tool, arm.urdf));
  arm.chain = std::move(chain);
  SAI_TRY(limits, parse_limits(n, arm.chain.dof()));
  arm.limits = std::move(limits);
  SAI_TRY(home_node, n.child("home"));
  SAI_TRY(home, parse_home(home_node, arm.limits));
  arm.home = std::move(home);
  SAI_TRY(capsules, parse_capsules(n, arm.chain.dof()));
  arm.capsules = std::move(capsules);
  SAI_TRY(hand, parse_hand(n, arm.chain.dof()));
  arm.hand = std::move(hand);
  if (n.has("spheres")) {
    SAI_TRY(sp_node, n.child("spheres"));
    SAI_TRY(file, sp_node.as_string());
    const fs::path path = (dir / file).lexically_normal();
    auto spheres = load_spheres(path, arm.chain.dof());
    if (!spheres) {
      return std::unexpected(sp_node.error(spheres.error().code, spheres.error().message));
    }
    arm.spheres = std::move(*spheres);
    arm.spheres_file = path;
  }
  if (n.has("collision_model")) {
    SAI_TRY(cm_node, n.child("collision_model"));
    SAI_TRY(cm, cm_node.as_string());
    if (cm == "spheres") {
      if (arm.spheres.empty()) {
        return invalid(cm_node, "collision_model: spheres needs a sphere set (spheres: <file>)");
      }
      arm.collision_model = CollisionModel::kSpheres;
    } else if (cm != "capsules") {
      return invalid(cm_node, "unknown collision_model '" + cm + "' (capsules or spheres)");
    }
  }
  SAI_TRY(self_collision, parse_self_collision(n, arm.chain.dof()));
  arm.self_collision = std::move(self_collision);
  return arm;
}

Result<std::vector<Box>> parse_boxes(const Node& root) {
  std::vector<Box> out;
  if (!root.has("static_boxes")) return out;
  SAI_TRY(list, root.child("static_boxes"));
  if (!list.is_sequence()) return invalid(list, "expected a list of boxes");
  for (size_t i = 0; i < list.size(); ++i) {
    SAI_TRY(n, list.at(i));
    SAI_CHECK(n.expect_keys({"name", "xyz", "rpy", "size"}));
    Box b;
    SAI_TRY(name, n.required_string("name"));
    b.name = name;
    SAI_CHECK(parse_box_geometry(n, b.pose, b.size));
    out.push_back(b);
  }
  return out;
}

Result<ServoConfig> parse_servo(const Node& root, const fs::path& dir) {
  ServoConfig s;
  if (!root.has("servo")) return s;
  SAI_TRY(n, root.child("servo"));
  SAI_CHECK(n.expect_keys({"rate_hz", "staleness_ms", "stop_decel_scale", "flight_recorder_len",
                           "ft_filter_order", "ft_cutoff_hz", "ft_sample_hz", "ft_calibration"}));
  auto positive = [&](const char* key, double fallback) -> Result<double> {
    SAI_TRY(v, n.get_double(key, fallback));
    if (!(v > 0.0)) return invalid(n, std::string(key) + " must be > 0, got " + num(v));
    return v;
  };
  SAI_TRY(rate, positive("rate_hz", s.rate_hz));
  SAI_TRY(stale, positive("staleness_ms", s.staleness_ms));
  SAI_TRY(decel, positive("stop_decel_scale", s.stop_decel_scale));
  if (decel > 1.0) return invalid(n, "stop_decel_scale must be in (0, 1], got " + num(decel));
  SAI_TRY(rec, n.get_int("flight_recorder_len", s.flight_recorder_len));
  if (rec < 1) return invalid(n, "flight_recorder_len must be >= 1, got " + std::to_string(rec));
  SAI_TRY(order, n.get_int("ft_filter_order", s.ft_filter_order));
  if (order < 1 || order > 8) {
    return invalid(n, "ft_filter_order must be in 1..8, got " + std::to_string(order));
  }
  SAI_TRY(cutoff, positive("ft_cutoff_hz", s.ft_cutoff_hz));
  SAI_TRY(sample, positive("ft_sample_hz", s.ft_sample_hz));
  if (cutoff >= 0.5 * sample) {
    return invalid(n, "ft_cutoff_hz (" + num(cutoff) + ") must be below the Nyquist frequency " +
                          num(0.5 * sample) + " Hz of ft_sample_hz");
  }
  s.rate_hz = rate;
  s.staleness_ms = stale;
  s.stop_decel_scale = decel;
  s.flight_recorder_len = rec;
  s.ft_filter_order = order;
  s.ft_cutoff_hz = cutoff;
  s.ft_sample_hz = sample;
  if (n.has("ft_calibration")) {
    SAI_TRY(f, n.required_string("ft_calibration"));
    s.ft_calibration = (dir / f).lexically_normal();
  }
  return s;
}

Result<FtSensorModel> parse_ft_sensor(const Node& n, const std::vector<ArmModel>& arms) {
  SAI_CHECK(n.expect_keys({"arm", "link", "xyz", "rpy"}));
  FtSensorModel ft;
  if (n.has("arm")) {
    SAI_TRY(arm_node, n.child("arm"));
    if (auto idx = arm_node.as_int()) {
      ft.arm = *idx;
    } else {
      SAI_TRY(name, arm_node.as_string());
      ft.arm = -1;
      for (size_t i = 0; i < arms.size(); ++i) {
        if (arms[i].name == name) ft.arm = static_cast<int>(i);
      }
      if (ft.arm < 0) return invalid(arm_node, "no arm named '" + name + "'");
    }
    if (ft.arm < 0 || ft.arm >= static_cast<int>(arms.size())) {
      return invalid(arm_node, "arm index " + std::to_string(ft.arm) + " out of range 0.." +
                                   std::to_string(arms.size() - 1));
    }
  }
  const int dof = arms[static_cast<size_t>(ft.arm)].chain.dof();
  SAI_TRY(link_node, n.child("link"));
  SAI_TRY(link, link_node.as_int());
  if (link < 0 || link > dof) {
    return invalid(link_node,
                   "link " + std::to_string(link) + " out of range 0.." + std::to_string(dof));
  }
  ft.link = link;
  SAI_TRY(xyz, get_vec3(n, "xyz", false));
  SAI_TRY(rpy, get_vec3(n, "rpy", false));
  ft.pose_in_link = math::pose_from_xyz_rpy(xyz, rpy);
  return ft;
}

Result<RobotModel> load_impl(const Node& root, const fs::path& source, int depth) {
  SAI_CHECK(root.expect_keys({"name", "arms", "static_boxes", "servo", "ft_sensor", "workspace",
                              "nmpc"}));  // nmpc: read by rt/nmpc (NmpcParams)
  const fs::path dir = source.parent_path();
  RobotModel m;
  m.source = source;
  SAI_TRY(name, root.required_string("name"));
  m.name = name;
  SAI_TRY(arms, root.child("arms"));
  if (!arms.is_sequence() || arms.size() == 0) return invalid(arms, "expected a list of >= 1 arms");
  for (size_t i = 0; i < arms.size(); ++i) {
    SAI_TRY(a, arms.at(i));
    SAI_TRY(arm, parse_arm(a, dir, depth));
    if (m.arm_index(arm.name) >= 0) return invalid(a, "duplicate arm name '" + arm.name + "'");
    m.arms.push_back(std::move(arm));
  }
  SAI_TRY(boxes, parse_boxes(root));
  m.static_boxes = std::move(boxes);
  SAI_TRY(servo, parse_servo(root, dir));
  m.servo = servo;
  if (root.has("ft_sensor")) {
    SAI_TRY(n, root.child("ft_sensor"));
    SAI_TRY(ft, parse_ft_sensor(n, m.arms));
    m.ft_sensor = ft;
  }
  if (root.has("workspace")) {
    SAI_TRY(n, root.child("workspace"));
    SAI_CHECK(n.expect_keys({"min", "max"}));
    SAI_TRY(mn, n.required_vec3("min"));
    SAI_TRY(mx, n.required_vec3("max"));
    if (!(mn.x() < mx.x() && mn.y() < mx.y() && mn.z() < mx.z())) {
      return invalid(n, "min must be < max on every axis");
    }
    m.workspace = WorkspaceBox{mn, mx};
  }
  return m;
}

std::string capsule_collision(const Capsule& c) {
  const Eigen::Vector3d d = c.p1 - c.p0;
  const double len = d.norm();
  const Eigen::Vector3d mid = 0.5 * (c.p0 + c.p1);
  Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
  if (len > 1e-12) {
    rot = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d / len).toRotationMatrix();
  }
  auto vec = [](const Eigen::Vector3d& v) {
    auto f = [](double x) { return num(std::abs(x) < 1e-12 ? 0.0 : x); };
    return f(v.x()) + " " + f(v.y()) + " " + f(v.z());
  };
  std::string out;
  if (c.use == CapsuleUse::kCapsulesOnly) return out;  // not part of the fine geometry
  auto sphere = [&](const Eigen::Vector3d& p, const char* end) {
    out += "    <collision name=\"" + c.name + "_" + end + "\">\n";
    out += "      <origin xyz=\"" + vec(p) + "\" rpy=\"0 0 0\"/>\n";
    out += "      <geometry><sphere radius=\"" + num(c.radius) + "\"/></geometry>\n";
    out += "    </collision>\n";
  };
  if (len > 1e-12) {
    out += "    <collision name=\"" + c.name + "\">\n";
    Eigen::Vector3d rpy = math::rpy_from_rotation(rot);
    for (double& a : rpy) {
      if (std::abs(a + std::numbers::pi) < 1e-9) a = std::numbers::pi;  // +-pi: write +pi
    }
    out += "      <origin xyz=\"" + vec(mid) + "\" rpy=\"" + vec(rpy) + "\"/>\n";
    out += "      <geometry><cylinder radius=\"" + num(c.radius) + "\" length=\"" + num(len) +
           "\"/></geometry>\n";
    out += "    </collision>\n";
  }
  sphere(c.p0, "p0");
  if (len > 1e-12) sphere(c.p1, "p1");
  return out;
}

std::string box_collision(const LinkBox& b) {
  auto vec = [](const Eigen::Vector3d& v) {
    auto f = [](double x) { return num(std::abs(x) < 1e-12 ? 0.0 : x); };
    return f(v.x()) + " " + f(v.y()) + " " + f(v.z());
  };
  std::string out = "    <collision name=\"" + b.name + "\">\n";
  out += "      <origin xyz=\"" + vec(b.pose.translation()) + "\" rpy=\"" +
         vec(math::rpy_from_rotation(b.pose.linear())) + "\"/>\n";
  out += "      <geometry><box size=\"" + vec(b.size) + "\"/></geometry>\n";
  out += "    </collision>\n";
  return out;
}

#undef SAI_TRY
#undef SAI_CHECK

}  // namespace

const char* to_string(CollisionModel m) {
  return m == CollisionModel::kSpheres ? "spheres" : "capsules";
}

bool SelfCollision::checks(int link_a, int link_b) const {
  if (!enabled || std::abs(link_a - link_b) <= 1) return false;
  const std::pair<int, int> p{std::min(link_a, link_b), std::max(link_a, link_b)};
  return std::find(skip.begin(), skip.end(), p) == skip.end();
}

std::vector<Capsule> ArmModel::bodies() const {
  std::vector<Capsule> out;
  if (collision_model == CollisionModel::kSpheres) {
    for (size_t i = 0; i < spheres.size(); ++i) {
      const Sphere& s = spheres[i];
      out.push_back(Capsule{s.source + "#" + std::to_string(i), s.link, s.center, s.center,
                            s.radius, CapsuleUse::kSpheresOnly});
    }
    return out;
  }
  for (const Capsule& c : capsules) {
    if (c.use != CapsuleUse::kSpheresOnly) out.push_back(c);
  }
  return out;
}

Result<void> ArmModel::use_collision_model(CollisionModel m) {
  if (m == CollisionModel::kSpheres && spheres.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "arm '" + name +
                          "' has no sphere set: name one with `spheres: <file>` in the robot "
                          "YAML (generate it with scripts/gen-spheres.py)");
  }
  collision_model = m;
  return {};
}

int RobotModel::total_dof() const {
  int n = 0;
  for (const auto& a : arms) n += a.chain.dof();
  return n;
}

int RobotModel::arm_index(const std::string& arm_name) const {
  for (size_t i = 0; i < arms.size(); ++i) {
    if (arms[i].name == arm_name) return static_cast<int>(i);
  }
  return -1;
}

Result<RobotModel> load_robot(const fs::path& yaml_file) { return load_file_impl(yaml_file, 0); }

Result<RobotModel> load_robot_from_string(const std::string& yaml_text, const fs::path& source) {
  auto root = Node::load_string(yaml_text, source.string());
  if (!root) return std::unexpected(root.error());
  return load_impl(*root, source, 0);
}

std::string urdf_text(const ArmModel& arm, const std::string& robot_name) {
  std::vector<kinematics::UrdfJointLimit> limits;
  for (const JointLimits& l : arm.limits) {
    limits.push_back({l.continuous, l.pos_min, l.pos_max, l.vel_max, l.effort_max});
  }
  std::vector<std::string> extras(static_cast<size_t>(arm.chain.dof() + 1));
  for (const Capsule& c : arm.capsules) extras[static_cast<size_t>(c.link)] += capsule_collision(c);
  for (const LinkBox& b : arm.hand) extras[static_cast<size_t>(b.link)] += box_collision(b);
  return arm.chain.to_urdf(robot_name, "", limits, extras);
}

Result<void> write_urdf(const ArmModel& arm, const std::string& robot_name, const fs::path& file) {
  return io::write_file_atomic(file, urdf_text(arm, robot_name));
}

}  // namespace sai::robot
