#include "sim/pour/pour_scene.hpp"

#include <cmath>
#include <numbers>

namespace sai::sim::pour {
namespace {

using liquid::Vec3f;

constexpr double kG = 9.81;

// Grasp: the tool frame sits on the source's -y side at grasp height, approach (z) along +y,
// so the wrist roll (last joint) is the tilt axis.
Eigen::Isometry3d grasp_in_source(const liquid::ContainerSpec& s, double grasp_height) {
  Eigen::Isometry3d g = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitZ();
  r.col(1) = Eigen::Vector3d::UnitX();
  r.col(2) = Eigen::Vector3d::UnitY();
  g.linear() = r;
  g.translation() =
      Eigen::Vector3d(0.0, -(0.5 * s.inner_diameter + s.wall_thickness), grasp_height);
  return g;
}

// Arm mount in the world: beside the scene, on the source's -y side.
Eigen::Isometry3d arm_mount() {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.translation() = Eigen::Vector3d(0.0, -0.45, 0.0);
  m.rotate(Eigen::AngleAxisd(0.5 * std::numbers::pi, Eigen::Vector3d::UnitZ()));  // faces +y
  return m;
}

}  // namespace

Result<std::vector<Vec3f>> fill_container(const liquid::ContainerShape& shape,
                                          const Eigen::Isometry3d& pose, double spacing, int count,
                                          std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jit(-0.01 * spacing, 0.01 * spacing);
  std::vector<Vec3f> out;
  out.reserve(static_cast<std::size_t>(count));
  const double top = shape.spec().depth - 0.5 * spacing;
  for (double z = 0.5 * spacing; z < top && static_cast<int>(out.size()) < count; z += spacing) {
    const double r = shape.inner_radius_at(z) - 0.5 * spacing;
    const int m = static_cast<int>(std::floor(r / spacing));
    for (int iy = -m; iy <= m && static_cast<int>(out.size()) < count; ++iy) {
      for (int ix = -m; ix <= m && static_cast<int>(out.size()) < count; ++ix) {
        const double x = ix * spacing, y = iy * spacing;
        if (x * x + y * y > r * r) continue;
        const Eigen::Vector3d w = pose * Eigen::Vector3d(x + jit(rng), y + jit(rng), z + jit(rng));
        out.push_back(
            {static_cast<float>(w.x()), static_cast<float>(w.y()), static_cast<float>(w.z())});
      }
    }
  }
  if (static_cast<int>(out.size()) < count) {
    return make_error(ErrorCode::kInvalidArgument,
                      "container '" + shape.spec().name + "' holds only " +
                          std::to_string(out.size()) + " particles at spacing " +
                          std::to_string(spacing) + " m, asked for " + std::to_string(count) +
                          ": reduce the fill volume / --particles or use a larger container");
  }
  return out;
}

Result<std::unique_ptr<PourScene>> PourScene::create(const SceneConfig& config,
                                                     const liquid::LiquidProfile& liquid) {
  auto v1 = liquid::validate(config.source, "source container '" + config.source.name + "'");
  if (!v1) return std::unexpected(v1.error());
  auto v2 = liquid::validate(config.receiver, "receiving container '" + config.receiver.name + "'");
  if (!v2) return std::unexpected(v2.error());
  auto v3 = liquid::validate(liquid, "liquid '" + liquid.name + "'");
  if (!v3) return std::unexpected(v3.error());
  if (!(config.solver.rest_distance >= 0.002 && config.solver.rest_distance <= 0.02)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "rest_distance must be in [0.002, 0.02] m (cup scale), got " +
                          std::to_string(config.solver.rest_distance));
  }
  auto design = filters::ButterworthDesign::lowpass(config.filter_order, config.sensor_rate_hz,
                                                    config.filter_cutoff_hz);
  if (!design) return std::unexpected(design.error());
  std::unique_ptr<PourScene> s(new PourScene(config, liquid, *design));
  const double d = config.solver.rest_distance;
  const int n = config.particles > 0
                    ? config.particles
                    : static_cast<int>(std::lround(config.fill_ml * 1e-6 / (d * d * d)));
  auto pts = fill_container(*s->source_shape_, s->source_pose(), d, n, config.seed);
  if (!pts) return std::unexpected(pts.error());
  s->solver_.add_particles(*pts);
  s->initial_ = n;
  const double tare = config.receiver.mass_kg * kG;
  s->filter_.reset_to({tare});
  s->track_arm();
  s->sample_sensor();
  return s;
}

PourScene::PourScene(const SceneConfig& config, const liquid::LiquidProfile& liquid,
                     const filters::ButterworthDesign& design)
    : config_(config),
      source_shape_(std::make_unique<liquid::ContainerShape>(config.source)),
      receiver_shape_(std::make_unique<liquid::ContainerShape>(config.receiver)),
      solver_(config.solver, liquid),
      pivot_(config.pivot),
      filter_(design),
      rng_(config.seed * 0x9E3779B97F4A7C15ull + 7) {
  receiver_pose_.translation() =
      config.receiver_position + Eigen::Vector3d(0, 0, config.receiver.bottom_thickness);
  src_id_ = solver_.add_container(source_shape_.get(), source_pose());
  recv_id_ = solver_.add_container(receiver_shape_.get(), receiver_pose_);
  particle_g_ = solver_.particle_mass() * 1000.0;
}

Eigen::Isometry3d PourScene::source_pose_for(const Eigen::Vector3d& pivot, double tilt) const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = pivot;
  t.rotate(Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()));
  t.translate(Eigen::Vector3d(0, 0, -config_.grasp_height));
  return t;
}

void PourScene::track_arm() {
  if (config_.arm_model == nullptr) return;
  const robot::ArmModel& arm = *config_.arm_model;
  const kinematics::Chain& chain = arm.chain;
  const int dof = chain.dof();
  if (arm_q_.empty()) arm_q_ = arm.home;
  const Eigen::Isometry3d target =
      arm_mount().inverse() * source_pose() * grasp_in_source(config_.source, config_.grasp_height);
  kinematics::ChainState st;
  kinematics::Jacobian6 j;
  const int iters = arm_err_ == 0.0 && time() == 0.0 ? 1000 : 50;
  Eigen::Matrix<double, 6, 1> e;
  for (int it = 0; it < iters; ++it) {
    chain.forward(arm_q_, st);
    e.head<3>() = target.translation() - st.ee.translation();
    const Eigen::AngleAxisd aa(target.linear() * st.ee.linear().transpose());
    e.tail<3>() = aa.angle() * aa.axis();
    if (e.norm() < 1e-7) break;
    chain.ee_jacobian(st, j);
    const Eigen::MatrixXd jj = j;
    const Eigen::MatrixXd a = jj * jj.transpose() + 1e-3 * Eigen::MatrixXd::Identity(6, 6);
    Eigen::VectorXd dq = jj.transpose() * a.ldlt().solve(e);
    const double big = dq.cwiseAbs().maxCoeff();
    if (big > 0.2) dq *= 0.2 / big;  // keep the direction, limit the step
    for (int i = 0; i < dof; ++i) arm_q_[static_cast<size_t>(i)] += dq(i);
  }
  chain.forward(arm_q_, st);
  arm_err_ = (target.translation() - st.ee.translation()).norm();
}

void PourScene::advance(double duration, const Eigen::Vector3d& pivot, double tilt_rad) {
  interpolate_motion(duration, config_.solver.substep_s, pivot_, tilt_, pivot, tilt_rad, [&] {
    solver_.set_container_pose(src_id_, source_pose());
    solver_.substep();
    if (solver_.time() + 1e-9 >= next_sample_t_) sample_sensor();
  });
  track_arm();
}

MassCounts PourScene::counts() const {
  MassCounts c;
  const auto& x = solver_.positions();
  const Eigen::Isometry3d si = source_pose().inverse();
  const Eigen::Isometry3d ri = receiver_pose_.inverse();
  for (const Vec3f& p : x) {
    const Eigen::Vector3d w(p.x, p.y, p.z);
    const Eigen::Vector3d a = si * w;
    if (source_shape_->in_cavity(static_cast<float>(a.x()), static_cast<float>(a.y()),
                                 static_cast<float>(a.z()))) {
      ++c.source;
      continue;
    }
    const Eigen::Vector3d b = ri * w;
    if (receiver_shape_->in_cavity(static_cast<float>(b.x()), static_cast<float>(b.y()),
                                   static_cast<float>(b.z()))) {
      ++c.receiver;
      continue;
    }
    ++c.spilled;
  }
  return c;
}

void PourScene::sample_sensor() {
  const MassCounts c = counts();
  const double true_n = (config_.receiver.mass_kg + grams(c.receiver) * 1e-3) * kG;
  const double raw = true_n + config_.sensor_noise_n * noise_(rng_);
  const double filtered = filter_.apply_channel(0, raw);
  measured_g_ = (filtered / kG - config_.receiver.mass_kg) * 1000.0;
  history_.push_back(
      {solver_.time(), tilt_, grams(c.source), grams(c.receiver), grams(c.spilled), measured_g_});
  next_sample_t_ += 1.0 / config_.sensor_rate_hz;
}

bool PourScene::containers_collide() const {
  // Sample the source's outer surface (rim, wall, bottom rings) against the receiver's solid.
  const liquid::ContainerSpec& s = config_.source;
  const double ro = 0.5 * s.inner_diameter + s.wall_thickness;
  const Eigen::Isometry3d sp = source_pose();
  const Eigen::Isometry3d ri = receiver_pose_.inverse();
  for (int k = 0; k < 24; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 24.0;
    for (double z : {-s.bottom_thickness, 0.5 * s.depth, s.depth}) {
      const Eigen::Vector3d q = ri * (sp * Eigen::Vector3d(ro * std::cos(a), ro * std::sin(a), z));
      float nx, ny, nz;
      if (receiver_shape_->signed_distance(static_cast<float>(q.x()), static_cast<float>(q.y()),
                                           static_cast<float>(q.z()), nx, ny, nz) < 0.0f)
        return true;
    }
  }
  return false;
}

}  // namespace sai::sim::pour
