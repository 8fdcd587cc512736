#include "rt/nmpc/scene.hpp"

#include <algorithm>
#include <cmath>

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/octree/octree.h>
#include <fcl/math/bv/OBBRSS.h>
#include <octomap/OcTree.h>

#include "shared/config/yaml_util.hpp"
#include "shared/kinematics/chain.hpp"
#include "shared/math/quaternion.hpp"

namespace sai::rt::nmpc {

namespace {

Result<Eigen::Isometry3d> read_pose(const config::Node& n) {
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy = Eigen::Vector3d::Zero();
  if (n.has("xyz")) {
    auto v = n.required_vec3("xyz");
    if (!v) return std::unexpected(v.error());
    xyz = *v;
  }
  if (n.has("rpy")) {
    auto v = n.required_vec3("rpy");
    if (!v) return std::unexpected(v.error());
    rpy = *v;
  }
  return math::pose_from_xyz_rpy(xyz, rpy);
}

Result<Eigen::Quaterniond> read_orientation(const config::Node& n, const Eigen::Quaterniond& dflt) {
  if (n.has("quat")) {
    auto c = n.child("quat");
    if (!c) return std::unexpected(c.error());
    auto v = c->as_doubles();
    if (!v) return std::unexpected(v.error());
    if (v->size() != 4) {
      return std::unexpected(
          c->error(ErrorCode::kInvalidArgument,
                   "expected [w, x, y, z], got " + std::to_string(v->size()) + " numbers"));
    }
    Eigen::Quaterniond q((*v)[0], (*v)[1], (*v)[2], (*v)[3]);
    if (q.norm() < 1e-6) {
      return std::unexpected(c->error(ErrorCode::kInvalidArgument, "quaternion has zero length"));
    }
    return q.normalized();
  }
  if (n.has("rpy")) {
    auto v = n.required_vec3("rpy");
    if (!v) return std::unexpected(v.error());
    return Eigen::Quaterniond(math::pose_from_xyz_rpy(Eigen::Vector3d::Zero(), *v).linear());
  }
  return dflt;
}

Result<void> read_obstacle(const config::Node& n, Obstacle& o, int index) {
  auto k =
      n.expect_keys({"id", "shape", "xyz", "rpy", "quat", "size", "velocity", "radius", "length"});
  if (!k) return std::unexpected(k.error());
  auto shape = n.required_string("shape");
  if (!shape) return std::unexpected(shape.error());
  o = Obstacle{};
  auto id = n.get_int("id", index + 1);
  if (!id) return std::unexpected(id.error());
  o.id = static_cast<std::uint32_t>(*id);
  auto xyz = n.required_vec3("xyz");
  if (!xyz) return std::unexpected(xyz.error());
  o.position = {xyz->x(), xyz->y(), xyz->z()};
  auto q = read_orientation(n, Eigen::Quaterniond::Identity());
  if (!q) return std::unexpected(q.error());
  o.orientation = {q->w(), q->x(), q->y(), q->z()};
  if (n.has("velocity")) {
    auto v = n.required_vec3("velocity");
    if (!v) return std::unexpected(v.error());
    o.velocity = {v->x(), v->y(), v->z()};
  }
  auto positive = [&](const char* key, double v) -> Result<void> {
    if (!(v > 0.0)) {
      auto c = n.child(key);
      return std::unexpected(
          (c ? *c : n)
              .error(ErrorCode::kInvalidArgument,
                     std::string("must be > 0, got ") + std::to_string(v) + " (sizes are in m)"));
    }
    return {};
  };
  if (*shape == "sphere") {
    o.shape = ObstacleShape::kSphere;
    auto r = n.required_double("radius");
    if (!r) return std::unexpected(r.error());
    auto p = positive("radius", *r);
    if (!p) return p;
    o.size = {*r, 0, 0};
  } else if (*shape == "box") {
    o.shape = ObstacleShape::kBox;
    auto s = n.required_vec3("size");
    if (!s) return std::unexpected(s.error());
    for (int i = 0; i < 3; ++i) {
      auto p = positive("size", (*s)[i]);
      if (!p) return p;
    }
    o.size = {s->x(), s->y(), s->z()};
  } else if (*shape == "capsule" || *shape == "cylinder") {
    o.shape = *shape == "capsule" ? ObstacleShape::kCapsule : ObstacleShape::kCylinder;
    auto r = n.required_double("radius");
    if (!r) return std::unexpected(r.error());
    auto p = positive("radius", *r);
    if (!p) return p;
    auto l = n.required_double("length");
    if (!l) return std::unexpected(l.error());
    p = positive("length", *l);
    if (!p) return p;
    o.size = {*r, *l, 0};
  } else {
    auto c = n.child("shape");
    return std::unexpected(
        (c ? *c : n)
            .error(ErrorCode::kInvalidArgument,
                   "unknown shape '" + *shape +
                       "' (use sphere, box, capsule, cylinder, mesh or octomap)"));
  }
  return {};
}

Result<StaticGeometry> read_geometry(const config::Node& n, const std::string& shape,
                                     const std::filesystem::path& dir) {
  StaticGeometry g;
  auto pose = read_pose(n);
  if (!pose) return std::unexpected(pose.error());
  g.pose = *pose;
  if (shape == "mesh") {
    auto k = n.expect_keys({"shape", "xyz", "rpy", "vertices", "triangles"});
    if (!k) return std::unexpected(k.error());
    auto vn = n.child("vertices");
    if (!vn) return std::unexpected(vn.error());
    auto tn = n.child("triangles");
    if (!tn) return std::unexpected(tn.error());
    std::vector<fcl::Vector3d> verts;
    for (size_t i = 0; i < vn->size(); ++i) {
      auto e = vn->at(i);
      if (!e) return std::unexpected(e.error());
      auto v = e->as_vec3();
      if (!v) return std::unexpected(v.error());
      verts.push_back(*v);
    }
    std::vector<fcl::Triangle> tris;
    for (size_t i = 0; i < tn->size(); ++i) {
      auto e = tn->at(i);
      if (!e) return std::unexpected(e.error());
      auto v = e->as_doubles();
      if (!v) return std::unexpected(v.error());
      if (v->size() != 3) {
        return std::unexpected(e->error(ErrorCode::kInvalidArgument, "expected 3 vertex indices"));
      }
      for (double x : *v) {
        if (x < 0 || x >= static_cast<double>(verts.size()) || x != std::floor(x)) {
          return std::unexpected(
              e->error(ErrorCode::kInvalidArgument, "vertex index " + std::to_string(x) +
                                                        " out of range [0, " +
                                                        std::to_string(verts.size()) + ")"));
        }
      }
      tris.emplace_back(static_cast<std::size_t>((*v)[0]), static_cast<std::size_t>((*v)[1]),
                        static_cast<std::size_t>((*v)[2]));
    }
    if (tris.empty()) {
      return std::unexpected(tn->error(ErrorCode::kInvalidArgument, "a mesh needs triangles"));
    }
    auto m = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
    m->beginModel();
    m->addSubModel(verts, tris);
    m->endModel();
    m->computeLocalAABB();
    g.geometry = m;
    return g;
  }
  // octomap
  auto k = n.expect_keys({"shape", "xyz", "rpy", "file", "points", "resolution"});
  if (!k) return std::unexpected(k.error());
  auto res = n.get_double("resolution", 0.05);
  if (!res) return std::unexpected(res.error());
  if (!(*res > 0)) {
    auto c = n.child("resolution");
    return std::unexpected(
        (c ? *c : n)
            .error(ErrorCode::kInvalidArgument, "must be > 0, got " + std::to_string(*res)));
  }
  std::shared_ptr<octomap::OcTree> tree;
  if (n.has("file")) {
    auto f = n.required_string("file");
    if (!f) return std::unexpected(f.error());
    std::filesystem::path p = *f;
    if (p.is_relative()) p = dir / p;
    tree = std::make_shared<octomap::OcTree>(*res);
    if (!std::filesystem::exists(p) || !tree->readBinary(p.string())) {
      auto c = n.child("file");
      return std::unexpected(
          (c ? *c : n)
              .error(ErrorCode::kNotFound, "cannot read OctoMap file '" + p.string() +
                                               "' (write it with octomap's writeBinary)"));
    }
  } else {
    auto pn = n.child("points");
    if (!pn) return std::unexpected(pn.error());
    tree = std::make_shared<octomap::OcTree>(*res);
    for (size_t i = 0; i < pn->size(); ++i) {
      auto e = pn->at(i);
      if (!e) return std::unexpected(e.error());
      auto v = e->as_vec3();
      if (!v) return std::unexpected(v.error());
      tree->updateNode(octomap::point3d(static_cast<float>(v->x()), static_cast<float>(v->y()),
                                        static_cast<float>(v->z())),
                       true);
    }
  }
  auto o = std::make_shared<fcl::OcTreed>(tree);
  o->computeLocalAABB();
  g.geometry = o;
  return g;
}

}  // namespace

Result<std::optional<std::filesystem::path>> peek_scene_robot(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  if (!root->has("robot")) return std::optional<std::filesystem::path>{};
  auto r = root->required_string("robot");
  if (!r) return std::unexpected(r.error());
  std::filesystem::path p = *r;
  if (p.is_relative()) p = file.parent_path() / p;
  return std::optional<std::filesystem::path>(p);
}

Result<Scene> load_scene(const std::filesystem::path& file, const robot::RobotModel& robot) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  if (!root->is_map()) return std::unexpected(root->error(ErrorCode::kParse, "expected a map"));
  auto keys =
      root->expect_keys({"name", "task", "robot", "start", "obstacles", "goals", "duration_s",
                         "planner_rate_hz", "success", "nmpc", "paper", "description"});
  if (!keys) return std::unexpected(keys.error());
  Scene s;
  s.source = file;
  auto name = root->get_string("name", file.stem().string());
  if (!name) return std::unexpected(name.error());
  s.name = *name;
  auto task = root->get_string("task", "");
  if (!task) return std::unexpected(task.error());
  s.task = *task;
  auto rp = peek_scene_robot(file);
  if (!rp) return std::unexpected(rp.error());
  s.robot = *rp;
  auto dur = root->get_double("duration_s", 10.0);
  if (!dur) return std::unexpected(dur.error());
  if (!(*dur > 0 && *dur <= 3600)) {
    return std::unexpected(
        root->error(ErrorCode::kInvalidArgument,
                    "duration_s: must be in (0, 3600], got " + std::to_string(*dur)));
  }
  s.duration_s = *dur;
  auto rate = root->get_double("planner_rate_hz", 100.0);
  if (!rate) return std::unexpected(rate.error());
  if (!(*rate >= 1 && *rate <= 1000)) {
    return std::unexpected(
        root->error(ErrorCode::kInvalidArgument,
                    "planner_rate_hz: must be in [1, 1000], got " + std::to_string(*rate)));
  }
  s.planner_rate_hz = *rate;
  const int na = static_cast<int>(robot.arms.size());
  s.start.assign(static_cast<std::size_t>(na), {});
  for (int a = 0; a < na; ++a)
    s.start[static_cast<std::size_t>(a)] = robot.arms[static_cast<std::size_t>(a)].home;
  if (root->has("start")) {
    auto st = root->child("start");
    if (!st) return std::unexpected(st.error());
    auto read_q = [&](const config::Node& n, int a) -> Result<void> {
      auto v = n.as_doubles();
      if (!v) return std::unexpected(v.error());
      const auto dof =
          static_cast<std::size_t>(robot.arms[static_cast<std::size_t>(a)].chain.dof());
      if (v->size() != dof) {
        return std::unexpected(n.error(ErrorCode::kInvalidArgument,
                                       "expected " + std::to_string(dof) +
                                           " joint positions, got " + std::to_string(v->size())));
      }
      s.start[static_cast<std::size_t>(a)] = *v;
      return {};
    };
    if (st->is_sequence()) {
      auto r = read_q(*st, 0);
      if (!r) return std::unexpected(r.error());
    } else {
      for (int a = 0; a < na; ++a) {
        const auto& an = robot.arms[static_cast<std::size_t>(a)].name;
        if (!st->has(an)) continue;
        auto c = st->child(an);
        if (!c) return std::unexpected(c.error());
        auto r = read_q(*c, a);
        if (!r) return std::unexpected(r.error());
      }
    }
  }
  if (root->has("obstacles")) {
    auto obs = root->child("obstacles");
    if (!obs) return std::unexpected(obs.error());
    if (!obs->is_sequence()) {
      return std::unexpected(obs->error(ErrorCode::kParse, "expected a list of obstacles"));
    }
    for (size_t i = 0; i < obs->size(); ++i) {
      auto on = obs->at(i);
      if (!on) return std::unexpected(on.error());
      auto shape = on->required_string("shape");
      if (!shape) return std::unexpected(shape.error());
      if (*shape == "mesh" || *shape == "octomap") {
        auto g = read_geometry(*on, *shape, file.parent_path());
        if (!g) return std::unexpected(g.error());
        s.geometry.push_back(*g);
        continue;
      }
      if (s.obstacles.count >= kMaxObstacles) {
        return std::unexpected(on->error(
            ErrorCode::kInvalidArgument,
            "too many primitive obstacles (at most " + std::to_string(kMaxObstacles) + ")"));
      }
      auto r = read_obstacle(*on, s.obstacles.items[static_cast<std::size_t>(s.obstacles.count)],
                             static_cast<int>(i));
      if (!r) return std::unexpected(r.error());
      ++s.obstacles.count;
    }
  }
  // Start end-effector poses for relative goals.
  std::vector<Eigen::Isometry3d> ee(static_cast<std::size_t>(na));
  for (int a = 0; a < na; ++a) {
    kinematics::ChainState fk;
    robot.arms[static_cast<std::size_t>(a)].chain.forward(s.start[static_cast<std::size_t>(a)], fk);
    ee[static_cast<std::size_t>(a)] = fk.ee;
  }
  auto goals = root->child("goals");
  if (!goals) return std::unexpected(goals.error());
  if (!goals->is_sequence() || goals->size() == 0) {
    return std::unexpected(goals->error(ErrorCode::kParse, "expected a non-empty list of goals"));
  }
  for (size_t i = 0; i < goals->size(); ++i) {
    auto gn = goals->at(i);
    if (!gn) return std::unexpected(gn.error());
    auto k = gn->expect_keys(
        {"arm", "t", "xyz", "offset", "rpy", "quat", "q", "approach", "allowed_contacts"});
    if (!k) return std::unexpected(k.error());
    SceneGoal g;
    if (gn->has("arm")) {
      auto an = gn->required_string("arm");
      if (!an) return std::unexpected(an.error());
      g.arm = robot.arm_index(*an);
      if (g.arm < 0) {
        auto c = gn->child("arm");
        return std::unexpected(
            (c ? *c : *gn)
                .error(ErrorCode::kNotFound, "unknown arm '" + *an + "' in " + robot.name));
      }
    }
    auto t = gn->get_double("t", 0.0);
    if (!t) return std::unexpected(t.error());
    g.t = *t;
    const auto& e0 = ee[static_cast<std::size_t>(g.arm)];
    Eigen::Vector3d p = e0.translation();
    Eigen::Isometry3d goal_q_pose = e0;  // q: the end-effector pose of that configuration
    const bool by_q = gn->has("q");
    if (by_q) {
      if (gn->has("xyz") || gn->has("offset") || gn->has("rpy") || gn->has("quat")) {
        return std::unexpected(gn->error(ErrorCode::kInvalidArgument,
                                         "a goal gives either q (joint configuration) or a pose "
                                         "(xyz / offset, rpy / quat), not both"));
      }
      auto qn = gn->child("q");
      if (!qn) return std::unexpected(qn.error());
      auto v = qn->as_doubles();
      if (!v) return std::unexpected(v.error());
      const auto& arm = robot.arms[static_cast<std::size_t>(g.arm)];
      if (v->size() != static_cast<std::size_t>(arm.chain.dof())) {
        return std::unexpected(qn->error(ErrorCode::kInvalidArgument,
                                         "expected " + std::to_string(arm.chain.dof()) +
                                             " joint positions, got " + std::to_string(v->size())));
      }
      for (std::size_t j = 0; j < v->size(); ++j) {
        const auto& lim = arm.limits[j];
        if (!lim.continuous && ((*v)[j] < lim.pos_min || (*v)[j] > lim.pos_max)) {
          return std::unexpected(qn->error(ErrorCode::kInvalidArgument,
                                           "joint " + std::to_string(j + 1) + " value " +
                                               std::to_string((*v)[j]) + " is outside its limits"));
        }
      }
      kinematics::ChainState fk;
      arm.chain.forward(*v, fk);
      goal_q_pose = fk.ee;
      p = fk.ee.translation();
    } else if (gn->has("xyz")) {
      auto v = gn->required_vec3("xyz");
      if (!v) return std::unexpected(v.error());
      p = *v;
    } else if (gn->has("offset")) {
      auto v = gn->required_vec3("offset");
      if (!v) return std::unexpected(v.error());
      p += *v;
    } else {
      return std::unexpected(gn->error(ErrorCode::kInvalidArgument,
                                       "a goal needs xyz (world) or offset (from the start)"));
    }
    auto q = by_q ? Result<Eigen::Quaterniond>(Eigen::Quaterniond(goal_q_pose.linear()))
                  : read_orientation(*gn, Eigen::Quaterniond(e0.linear()));
    if (!q) return std::unexpected(q.error());
    // approach: d (m): a pre-grasp goal d back along the goal's tool z (the approach axis).
    if (gn->has("approach")) {
      auto d = gn->get_double("approach", 0.0);
      if (!d) return std::unexpected(d.error());
      if (!(*d >= 0.0 && *d <= 0.5)) {
        auto c = gn->child("approach");
        return std::unexpected(
            (c ? *c : *gn)
                .error(ErrorCode::kInvalidArgument,
                       "approach must be in [0, 0.5] m, got " + std::to_string(*d)));
      }
      p -= *d * (q->normalized().toRotationMatrix().col(2));
    }
    if (gn->has("allowed_contacts")) {
      auto an = gn->child("allowed_contacts");
      if (!an) return std::unexpected(an.error());
      auto ids = an->as_doubles();
      if (!ids) return std::unexpected(ids.error());
      if (ids->size() > static_cast<std::size_t>(kMaxAllowedContacts)) {
        return std::unexpected(an->error(ErrorCode::kInvalidArgument,
                                         "at most " + std::to_string(kMaxAllowedContacts) +
                                             " ids, got " + std::to_string(ids->size())));
      }
      for (double id : *ids) {
        bool known = false;
        for (int l = 0; l < s.obstacles.count; ++l) {
          known =
              known || static_cast<double>(s.obstacles.items[static_cast<std::size_t>(l)].id) == id;
        }
        if (!known) {
          return std::unexpected(
              an->error(ErrorCode::kNotFound,
                        "unknown obstacle id " + std::to_string(static_cast<long long>(id))));
        }
        g.pose.allowed_contacts[static_cast<std::size_t>(g.pose.allowed_contacts_count++)] =
            static_cast<std::uint32_t>(id);
      }
    }
    g.pose.position = {p.x(), p.y(), p.z()};
    g.pose.orientation = {q->w(), q->x(), q->y(), q->z()};
    g.pose.seq = i + 1;
    s.goals.push_back(g);
  }
  std::stable_sort(s.goals.begin(), s.goals.end(),
                   [](const SceneGoal& a, const SceneGoal& b) { return a.t < b.t; });
  if (root->has("success")) {
    auto sn = root->child("success");
    if (!sn) return std::unexpected(sn.error());
    auto k = sn->expect_keys({"pos_tol", "ori_tol", "orientation"});
    if (!k) return std::unexpected(k.error());
    auto pt = sn->get_double("pos_tol", s.pos_tol);
    if (!pt) return std::unexpected(pt.error());
    auto ot = sn->get_double("ori_tol", s.ori_tol);
    if (!ot) return std::unexpected(ot.error());
    auto oo = sn->get_bool("orientation", s.orientation);
    if (!oo) return std::unexpected(oo.error());
    s.pos_tol = *pt;
    s.ori_tol = *ot;
    s.orientation = *oo;
  }
  if (root->has("paper")) {
    auto pn = root->child("paper");
    if (!pn) return std::unexpected(pn.error());
    for (const auto& kv : pn->raw()) {
      const std::string key = kv.first.as<std::string>();
      auto v = pn->required_double(key);
      if (!v) return std::unexpected(v.error());
      s.paper[key] = *v;
    }
  }
  if (root->has("nmpc")) {
    // Validated here so that a bad override fails at load time.
    auto sec = root->child("nmpc");
    if (!sec) return std::unexpected(sec.error());
    auto p = parse_nmpc_params(*sec, NmpcParams{});
    if (!p) return std::unexpected(p.error());
  }
  return s;
}

}  // namespace sai::rt::nmpc
