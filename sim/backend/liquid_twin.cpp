#include "sim/backend/liquid_twin.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include <pthread.h>

#include "sim/pour/pour_scene.hpp"

namespace sai::sim {

namespace {
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}
}  // namespace

Result<std::unique_ptr<LiquidTwin>> LiquidTwin::create(const LiquidTwinConfig& config,
                                                       const robot::ArmModel& model, SimArm& arm,
                                                       const robot::FtSensorModel& mount,
                                                       SimFtSensor& sensor) {
  if (auto v = liquid::validate(config.liquid, "liquid '" + config.liquid.name + "'"); !v) {
    return std::unexpected(v.error());
  }
  if (auto v = liquid::validate(config.container, "container '" + config.container.name + "'");
      !v) {
    return std::unexpected(v.error());
  }
  if (auto v = liquid::validate(config.receiver, "receiver '" + config.receiver.name + "'"); !v) {
    return std::unexpected(v.error());
  }
  if (!std::isfinite(config.fill_g) || config.fill_g <= 0.0 || config.fill_g > 5000.0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--fill-g " + num(config.fill_g) + " is outside (0, 5000] g");
  }
  if (!(config.sensor_period_s > 0.0) || !(config.solver.substep_s > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "liquid twin: substep and sensor period must be > 0 s");
  }
  std::unique_ptr<LiquidTwin> t(new LiquidTwin(config, model, arm, mount, sensor));
  // The grasp, from the current (home) pose: the container upright, its axis ahead of the tool
  // point by its outer radius, away from the arm's base, the tool point grasp_height above the
  // inner bottom.
  const auto& q = arm.true_position();
  const std::span<const double> qs(q.data(), static_cast<std::size_t>(arm.dof()));
  model.chain.forward(qs, t->fk_);
  const Eigen::Isometry3d ee = t->fk_.ee;
  Eigen::Vector3d ahead = ee.translation() - t->fk_.link[0].translation();
  ahead.z() = 0.0;
  if (ahead.norm() < 1e-3) ahead = Eigen::Vector3d::UnitX();
  ahead.normalize();
  Eigen::Isometry3d cup = Eigen::Isometry3d::Identity();
  cup.linear().col(0) = ahead;
  cup.linear().col(1) = Eigen::Vector3d::UnitZ().cross(ahead);
  cup.linear().col(2) = Eigen::Vector3d::UnitZ();
  const auto& c = config.container;
  cup.translation() = ee.translation() + (0.5 * c.inner_diameter + c.wall_thickness) * ahead -
                      config.grasp_height * Eigen::Vector3d::UnitZ();
  t->cup_in_ee_ = ee.inverse() * cup;
  t->receiver_pose_.translation() = cup.translation() + config.receiver_ahead * ahead;
  t->receiver_pose_.translation().z() = config.solver.table_z;
  t->pour_frame_.linear() = cup.linear();
  t->pour_frame_.translation() = t->receiver_pose_.translation();
  const double cup_bottom = cup.translation().z() - c.bottom_thickness;
  const double receiver_top = config.solver.table_z + config.receiver.depth + 0.01;
  if (cup_bottom < receiver_top) {
    return make_error(ErrorCode::kInvalidArgument,
                      "liquid twin: in the home pose the held container's bottom is at z = " +
                          num(cup_bottom) + " m, below the receiver's rim (" + num(receiver_top) +
                          " m): use a robot whose home holds the hand higher");
  }

  t->feed_.position = q;
  t->feed_.stamp_ns = 0;
  if (config.model == LiquidModel::kRom) {
    if (auto r = t->create_rom(cup); !r) return std::unexpected(r.error());
    return t;
  }
  t->dt_ = config.solver.substep_s;
  t->cup_shape_ = std::make_unique<liquid::ContainerShape>(config.container);
  t->receiver_shape_ = std::make_unique<liquid::ContainerShape>(config.receiver);
  t->solver_ = std::make_unique<liquid::PbfSolver>(config.solver, config.liquid);
  t->cup_id_ = t->solver_->add_container(t->cup_shape_.get(), cup);
  t->receiver_id_ = t->solver_->add_container(t->receiver_shape_.get(), t->receiver_pose_);
  t->particle_g_ = t->solver_->particle_mass() * 1e3;
  const int count = static_cast<int>(std::lround(config.fill_g / t->particle_g_));
  auto pts = pour::fill_container(*t->cup_shape_, cup, config.solver.rest_distance,
                                  std::max(1, count), config.seed);
  if (!pts) {
    return make_error(pts.error().code,
                      "--fill-g " + num(config.fill_g) + ": " + pts.error().message);
  }
  t->solver_->add_particles(*pts);
  t->v_before_.assign(pts->size(), liquid::Vec3f{});
  t->per_update_ =
      std::max(1, static_cast<int>(std::lround(config.sensor_period_s / config.solver.substep_s)));
  t->source_g_.store(static_cast<double>(pts->size()) * t->particle_g_);
  return t;
}

LiquidTwin::LiquidTwin(const LiquidTwinConfig& config, const robot::ArmModel& model, SimArm& arm,
                       const robot::FtSensorModel& mount, SimFtSensor& sensor)
    : config_(config), model_(model), arm_(arm), mount_(mount), sensor_(sensor) {}

LiquidTwin::~LiquidTwin() { stop(); }

Eigen::Isometry3d LiquidTwin::container_pose(std::span<const double> q) const {
  kinematics::ChainState fk;
  model_.chain.forward(q, fk);
  return fk.ee * cup_in_ee_;
}

LiquidTruth LiquidTwin::truth() const {
  return {source_g_.load(std::memory_order_relaxed), receiver_g_.load(std::memory_order_relaxed),
          spilled_g_.load(std::memory_order_relaxed), sim_time_.load(std::memory_order_relaxed)};
}

void LiquidTwin::substep_and_measure() {
  auto& jf = arm_.joint_feed();
  if (jf.update()) feed_ = jf.read();
  const std::span<const double> q(feed_.position.data(), static_cast<std::size_t>(arm_.dof()));
  model_.chain.forward(q, fk_);
  const Eigen::Isometry3d cup = fk_.ee * cup_in_ee_;
  solver_->set_container_pose(cup_id_, cup);
  solver_->substep();

  const auto& x = solver_->positions();
  const auto& v = solver_->velocities();
  const auto& ids = solver_->ids();
  const float inv_dt = static_cast<float>(1.0 / config_.solver.substep_s);
  const double m = solver_->particle_mass();
  const Eigen::Vector3d g(0.0, 0.0, config_.solver.gravity);
  int in_src = 0, in_recv = 0;
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  Eigen::Vector3d mx = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < x.size(); ++k) {
    const liquid::Vec3f& vb = v_before_[ids[k]];
    const liquid::Vec3f qs = solver_->to_local(cup_id_, x[k]);
    if (cup_shape_->in_cavity(qs.x, qs.y, qs.z)) {
      ++in_src;
      const Eigen::Vector3d a((v[k].x - vb.x) * inv_dt, (v[k].y - vb.y) * inv_dt,
                              (v[k].z - vb.z) * inv_dt);
      f += m * (g - a);  // the force the liquid exerts on its container
      mx += m * Eigen::Vector3d(x[k].x, x[k].y, x[k].z);
    } else {
      const liquid::Vec3f qr = solver_->to_local(receiver_id_, x[k]);
      if (receiver_shape_->in_cavity(qr.x, qr.y, qr.z)) ++in_recv;
    }
    v_before_[ids[k]] = v[k];
  }
  force_sum_ += f;
  moment_sum_ += mx;
  weight_sum_ += m * in_src;
  ++averaged_;
  const auto n = static_cast<int>(x.size());
  source_g_.store(in_src * particle_g_, std::memory_order_relaxed);
  receiver_g_.store(in_recv * particle_g_, std::memory_order_relaxed);
  spilled_g_.store((n - in_src - in_recv) * particle_g_, std::memory_order_relaxed);
  sim_time_.store(solver_->time(), std::memory_order_relaxed);
  substeps_.fetch_add(1, std::memory_order_relaxed);

  if (averaged_ < per_update_) return;
  // The held load: the container's own weight at its centre (a third of the depth up) plus the
  // liquid's force at the contained liquid's centre of mass.
  const Eigen::Vector3d f_liq = force_sum_ / averaged_;
  const Eigen::Vector3d c_liq =
      weight_sum_ > 0.0 ? Eigen::Vector3d(moment_sum_ / weight_sum_) : cup.translation();
  const Eigen::Vector3d f_cup = config_.container.mass_kg * g;
  const Eigen::Vector3d c_cup = cup * Eigen::Vector3d(0.0, 0.0, config_.container.depth / 3.0);
  const double wl = f_liq.norm(), wc = f_cup.norm();
  const Eigen::Vector3d point =
      wl + wc > 0.0 ? Eigen::Vector3d((wl * c_liq + wc * c_cup) / (wl + wc)) : c_cup;
  const Eigen::Isometry3d sensor =
      fk_.link[static_cast<std::size_t>(mount_.link)] * mount_.pose_in_link;
  sensor_.set_held_load({f_liq + f_cup, sensor.inverse() * point});
  force_sum_.setZero();
  moment_sum_.setZero();
  weight_sum_ = 0.0;
  averaged_ = 0;
}

Result<void> LiquidTwin::create_rom(const Eigen::Isometry3d& cup) {
  sim::pour::SceneConfig sc;
  sc.solver = config_.solver;
  sc.source = config_.container;
  sc.receiver = config_.receiver;
  sc.fill_ml = config_.fill_g / (config_.liquid.density * 1e-3);
  sc.particles = 0;
  sc.grasp_height = config_.grasp_height;
  sc.seed = config_.seed;
  sc.receiver_position = Eigen::Vector3d::Zero();  // the pour frame's origin
  sc.pivot = pour_frame_.inverse() * (cup * Eigen::Vector3d(0.0, 0.0, config_.grasp_height));
  auto plant = sim::pour::RomPlant::create(sc, config_.liquid, config_.rom);
  if (!plant) {
    return make_error(plant.error().code, "--liquid-model rom: " + plant.error().message);
  }
  rom_ = std::move(*plant);
  dt_ = 1.0 / sc.sensor_rate_hz;
  per_update_ = 1;
  source_g_.store(rom_->masses().source_g);
  return {};
}

// ROM substep: the cup's pose as the ROM's pivot and tilt in the pour frame, one ROM substep,
// then the held load (container + the liquid still in it, at a quarter of the depth).
void LiquidTwin::rom_substep() {
  auto& jf = arm_.joint_feed();
  if (jf.update()) feed_ = jf.read();
  const std::span<const double> q(feed_.position.data(), static_cast<std::size_t>(arm_.dof()));
  model_.chain.forward(q, fk_);
  const Eigen::Isometry3d cup = fk_.ee * cup_in_ee_;
  const Eigen::Isometry3d local = pour_frame_.inverse() * cup;
  const Eigen::Vector3d axis = local.linear().col(2);
  const double tilt = std::atan2(axis.x(), axis.z());
  const Eigen::Vector3d pivot = local * Eigen::Vector3d(0.0, 0.0, config_.grasp_height);
  rom_->advance(dt_, pivot, tilt);
  const sim::pour::PlantMasses m = rom_->masses();
  source_g_.store(m.source_g, std::memory_order_relaxed);
  receiver_g_.store(m.receiver_g, std::memory_order_relaxed);
  spilled_g_.store(m.spilled_g, std::memory_order_relaxed);
  sim_time_.store(rom_->time(), std::memory_order_relaxed);
  substeps_.fetch_add(1, std::memory_order_relaxed);
  const Eigen::Vector3d g(0.0, 0.0, config_.solver.gravity);
  const Eigen::Vector3d f_liq = m.source_g * 1e-3 * g;
  const Eigen::Vector3d f_cup = config_.container.mass_kg * g;
  const Eigen::Vector3d c_liq = cup * Eigen::Vector3d(0.0, 0.0, config_.container.depth / 4.0);
  const Eigen::Vector3d c_cup = cup * Eigen::Vector3d(0.0, 0.0, config_.container.depth / 3.0);
  const double wl = f_liq.norm(), wc = f_cup.norm();
  const Eigen::Vector3d point =
      wl + wc > 0.0 ? Eigen::Vector3d((wl * c_liq + wc * c_cup) / (wl + wc)) : c_cup;
  const Eigen::Isometry3d sensor =
      fk_.link[static_cast<std::size_t>(mount_.link)] * mount_.pose_in_link;
  sensor_.set_held_load({f_liq + f_cup, sensor.inverse() * point});
}

void LiquidTwin::step_once() {
  if (rom_) {
    rom_substep();
  } else {
    substep_and_measure();
  }
}

Result<void> LiquidTwin::start() {
  if (running_.load()) return {};
  running_.store(true);
  try {
    thread_ = std::thread([this] { run(); });
  } catch (const std::system_error& e) {
    running_.store(false);
    return make_error(ErrorCode::kInternal, std::string("liquid thread: ") + e.what());
  }
  pthread_setname_np(thread_.native_handle(), "sai-liquid");
  return {};
}

void LiquidTwin::stop() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

void LiquidTwin::run() {
  using clock = std::chrono::steady_clock;
  const double dt = dt_;
  constexpr double kMaxBacklogS = 0.05;  // behind by more: drop the rest, keep following the arm
  auto t0 = clock::now();
  double sim = 0.0;
  auto win_wall = t0;
  double win_sim = 0.0;
  while (running_.load(std::memory_order_relaxed)) {
    const auto now = clock::now();
    double wall = std::chrono::duration<double>(now - t0).count();
    if (sim > wall) {  // ahead of real time: wait
      std::this_thread::sleep_for(std::chrono::duration<double>(std::min(sim - wall, 0.005)));
      continue;
    }
    if (wall - sim > kMaxBacklogS) {
      t0 += std::chrono::duration_cast<clock::duration>(
          std::chrono::duration<double>(wall - sim - kMaxBacklogS));
    }
    step_once();
    sim += dt;
    const auto after = clock::now();
    const double w = std::chrono::duration<double>(after - win_wall).count();
    if (w >= 1.0 || (win_sim == 0.0 && w >= 0.25)) {
      rtf_.store((sim - win_sim) / w, std::memory_order_relaxed);
      win_wall = after;
      win_sim = sim;
    }
  }
}

}  // namespace sai::sim
