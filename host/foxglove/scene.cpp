#include "host/foxglove/scene.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include <set>

namespace sai::host::foxglove {

namespace {

void add_file(const google::protobuf::FileDescriptor* f, std::set<std::string>& seen,
              google::protobuf::FileDescriptorSet& set) {
  if (!seen.insert(f->name()).second) return;
  for (int i = 0; i < f->dependency_count(); ++i) add_file(f->dependency(i), seen, set);
  f->CopyTo(set.add_file());
}

void set_stamp(google::protobuf::Timestamp* t, std::int64_t ns) {
  t->set_seconds(ns / 1'000'000'000);
  t->set_nanos(static_cast<std::int32_t>(ns % 1'000'000'000));
}

void set_pose(::foxglove::Pose* p, const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  p->mutable_position()->set_x(t.x());
  p->mutable_position()->set_y(t.y());
  p->mutable_position()->set_z(t.z());
  p->mutable_orientation()->set_x(q.x());
  p->mutable_orientation()->set_y(q.y());
  p->mutable_orientation()->set_z(q.z());
  p->mutable_orientation()->set_w(q.w());
}

void set_color(::foxglove::Color* c, double r, double g, double b, double a) {
  c->set_r(r);
  c->set_g(g);
  c->set_b(b);
  c->set_a(a);
}

// A capsule p0-p1 of radius r: a cylinder along the segment plus a sphere at each end.
void add_capsule(::foxglove::SceneEntity* e, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                 double r, double cr, double cg, double cb, double ca) {
  const Eigen::Vector3d d = p1 - p0;
  const double len = d.norm();
  if (len > 1e-9) {
    auto* cyl = e->add_cylinders();
    const Eigen::Quaterniond q =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d / len);
    set_pose(cyl->mutable_pose(), 0.5 * (p0 + p1), q);
    cyl->mutable_size()->set_x(2 * r);
    cyl->mutable_size()->set_y(2 * r);
    cyl->mutable_size()->set_z(len);
    cyl->set_bottom_scale(1.0);
    cyl->set_top_scale(1.0);
    set_color(cyl->mutable_color(), cr, cg, cb, ca);
  }
  for (const auto* p : {&p0, &p1}) {
    auto* s = e->add_spheres();
    set_pose(s->mutable_pose(), *p, Eigen::Quaterniond::Identity());
    s->mutable_size()->set_x(2 * r);
    s->mutable_size()->set_y(2 * r);
    s->mutable_size()->set_z(2 * r);
    set_color(s->mutable_color(), cr, cg, cb, ca);
  }
}

}  // namespace

std::string descriptor_set(const google::protobuf::Descriptor* d) {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> seen;
  add_file(d->file(), seen, set);
  return set.SerializeAsString();
}

SceneBuilder::SceneBuilder(robot::RobotModel model) : model_(std::move(model)) {
  fk_.resize(model_.arms.size());
}

void SceneBuilder::set_obstacles(const v1::ObstacleSet& set) {
  if (set.arm().empty()) obstacles_.clear();
  obstacles_[set.arm()] = set;
}

void SceneBuilder::set_horizon(const v1::PlanHorizon& horizon, std::int64_t log_ns) {
  if (model_.arm_index(horizon.arm()) < 0) return;
  horizons_[horizon.arm()] = {horizon, log_ns};
}

bool SceneBuilder::build(const v1::RobotState& rs, std::int64_t log_ns,
                         ::foxglove::FrameTransforms& tf_out, ::foxglove::SceneUpdate& scene_out) {
  ::foxglove::FrameTransforms tf;
  ::foxglove::SceneUpdate scene;
  bool any = false;
  scene.add_deletions()->set_type(::foxglove::SceneEntityDeletion::ALL);
  set_stamp(scene.mutable_deletions(0)->mutable_timestamp(), log_ns);
  auto add_tf = [&](const std::string& parent, const std::string& child,
                    const Eigen::Isometry3d& T) {
    auto* t = tf.add_transforms();
    set_stamp(t->mutable_timestamp(), log_ns);
    t->set_parent_frame_id(parent);
    t->set_child_frame_id(child);
    const Eigen::Quaterniond q(T.rotation());
    t->mutable_translation()->set_x(T.translation().x());
    t->mutable_translation()->set_y(T.translation().y());
    t->mutable_translation()->set_z(T.translation().z());
    t->mutable_rotation()->set_x(q.x());
    t->mutable_rotation()->set_y(q.y());
    t->mutable_rotation()->set_z(q.z());
    t->mutable_rotation()->set_w(q.w());
  };
  for (const auto& a : rs.arms()) {
    const int idx = model_.arm_index(a.arm());
    if (idx < 0) continue;
    const auto& arm = model_.arms[static_cast<std::size_t>(idx)];
    const int dof = arm.chain.dof();
    if (a.position_size() != dof) continue;
    any = true;
    auto& st = fk_[static_cast<std::size_t>(idx)];
    arm.chain.forward(std::span<const double>(a.position().data(), static_cast<std::size_t>(dof)),
                      st);
    add_tf("world", a.arm() + "/link0", st.link[0]);
    for (int i = 1; i <= dof; ++i) {
      add_tf(a.arm() + "/link" + std::to_string(i - 1), a.arm() + "/link" + std::to_string(i),
             st.link[static_cast<std::size_t>(i - 1)].inverse() *
                 st.link[static_cast<std::size_t>(i)]);
    }
    add_tf(a.arm() + "/link" + std::to_string(dof), a.arm() + "/ee",
           st.link[static_cast<std::size_t>(dof)].inverse() * st.ee);
    auto* e = scene.add_entities();
    set_stamp(e->mutable_timestamp(), log_ns);
    e->set_frame_id("world");
    e->set_id(a.arm() + "/capsules");
    for (const auto& c : arm.capsules) {
      const auto& T = st.link[static_cast<std::size_t>(c.link)];
      add_capsule(e, T * c.p0, T * c.p1, c.radius, 0.2, 0.5, 0.9, 0.5);
    }
  }
  for (const auto& [arm, set] : obstacles_) {
    for (const auto& o : set.obstacles()) {
      auto* e = scene.add_entities();
      set_stamp(e->mutable_timestamp(), log_ns);
      e->set_frame_id("world");
      e->set_id("obstacle/" + (arm.empty() ? std::string() : arm + "/") + std::to_string(o.id()));
      const auto& p = o.pose().position();
      const auto& q = o.pose().orientation();
      const Eigen::Vector3d c(p.x(), p.y(), p.z());
      Eigen::Quaterniond rq(q.w(), q.x(), q.y(), q.z());
      if (rq.norm() < 1e-9) rq = Eigen::Quaterniond::Identity();
      rq.normalize();
      const auto& s = o.size();
      if (o.shape() == v1::Obstacle::SPHERE) {
        auto* sp = e->add_spheres();
        set_pose(sp->mutable_pose(), c, rq);
        sp->mutable_size()->set_x(2 * s.x());
        sp->mutable_size()->set_y(2 * s.x());
        sp->mutable_size()->set_z(2 * s.x());
        set_color(sp->mutable_color(), 0.9, 0.3, 0.2, 0.6);
      } else if (o.shape() == v1::Obstacle::BOX) {
        auto* b = e->add_cubes();
        set_pose(b->mutable_pose(), c, rq);
        b->mutable_size()->set_x(s.x());
        b->mutable_size()->set_y(s.y());
        b->mutable_size()->set_z(s.z());
        set_color(b->mutable_color(), 0.9, 0.3, 0.2, 0.6);
      } else {
        // Capsule / cylinder {r, length} along the obstacle's z axis.
        const Eigen::Vector3d half = rq * Eigen::Vector3d(0, 0, 0.5 * s.y());
        if (o.shape() == v1::Obstacle::CAPSULE) {
          add_capsule(e, c - half, c + half, s.x(), 0.9, 0.3, 0.2, 0.6);
        } else {
          auto* cy = e->add_cylinders();
          set_pose(cy->mutable_pose(), c, rq);
          cy->mutable_size()->set_x(2 * s.x());
          cy->mutable_size()->set_y(2 * s.x());
          cy->mutable_size()->set_z(s.y());
          cy->set_bottom_scale(1.0);
          cy->set_top_scale(1.0);
          set_color(cy->mutable_color(), 0.9, 0.3, 0.2, 0.6);
        }
      }
    }
  }
  for (auto it = horizons_.begin(); it != horizons_.end();) {
    const auto& [h, at] = it->second;
    if (log_ns - at > kHorizonMaxAgeNs || h.points_size() == 0) {
      it = horizons_.erase(it);  // stale: the planner stopped planning (no goal, hold, failure)
      continue;
    }
    auto* e = scene.add_entities();
    set_stamp(e->mutable_timestamp(), log_ns);
    e->set_frame_id("world");
    e->set_id(it->first + "/plan");
    auto* l = e->add_lines();
    l->set_type(::foxglove::LinePrimitive::LINE_STRIP);
    set_pose(l->mutable_pose(), Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity());
    l->set_thickness(0.006);
    l->set_scale_invariant(false);
    set_color(l->mutable_color(), 0.1, 0.8, 0.3, 0.9);
    for (const auto& p : h.points()) {
      auto* pt = l->add_points();
      pt->set_x(p.ee().x());
      pt->set_y(p.ee().y());
      pt->set_z(p.ee().z());
    }
    const auto& end = h.points(h.points_size() - 1).ee();
    auto* s = e->add_spheres();
    set_pose(s->mutable_pose(), Eigen::Vector3d(end.x(), end.y(), end.z()),
             Eigen::Quaterniond::Identity());
    s->mutable_size()->set_x(0.02);
    s->mutable_size()->set_y(0.02);
    s->mutable_size()->set_z(0.02);
    set_color(s->mutable_color(), 0.1, 0.8, 0.3, 0.9);
    ++it;
  }
  if (!any) return false;
  tf_out = std::move(tf);
  scene_out = std::move(scene);
  return true;
}

}  // namespace sai::host::foxglove
