#include "sim/arm/sim_ft_sensor.hpp"

#include "shared/realtime/clock.hpp"

namespace sai::sim {

SimFtSensor::SimFtSensor(const SimArm& arm, const robot::ArmModel& model,
                         robot::FtSensorModel mount, SimFtParams params, Clock clock)
    : arm_(arm),
      model_(model),
      mount_(mount),
      params_(params),
      clock_(clock ? std::move(clock) : Clock(realtime::monotonic_ns)),
      period_ns_(static_cast<std::int64_t>(1e9 / params.rate_hz)),
      rng_(params.seed) {}

void SimFtSensor::set_external(const Eigen::Vector3d& force, const Eigen::Vector3d& torque) {
  ext_force_ = force;
  ext_torque_ = torque;
}

void SimFtSensor::ideal_wrench(std::span<const double> q, Eigen::Vector3d& force,
                               Eigen::Vector3d& torque) const {
  model_.chain.forward(q, fk_);
  const Eigen::Isometry3d sensor =
      fk_.link[static_cast<std::size_t>(mount_.link)] * mount_.pose_in_link;
  const Eigen::Vector3d g_sensor = sensor.linear().transpose() * params_.gravity;
  const Eigen::Vector3d held = sensor.linear().transpose() * held_.force_world;
  force = params_.mass_kg * g_sensor + params_.force_bias + ext_force_ + held;
  torque = params_.com_m.cross(params_.mass_kg * g_sensor) + params_.torque_bias + ext_torque_ +
           held_.point_sensor.cross(held);
}

hal::HalStatus SimFtSensor::read(hal::WrenchSample& out) noexcept {
  const std::int64_t now = clock_();
  if (next_sample_ns_ != 0 && now < next_sample_ns_) {
    out = last_;
    return hal::HalStatus::kStale;
  }
  // Keep the sampling grid; skip missed samples.
  if (next_sample_ns_ == 0) next_sample_ns_ = now;
  while (next_sample_ns_ <= now) next_sample_ns_ += period_ns_;

  if (held_in_.update()) held_ = held_in_.read();
  Eigen::Vector3d f;
  Eigen::Vector3d t;
  const auto& q = arm_.true_position();
  ideal_wrench(std::span<const double>(q.data(), static_cast<std::size_t>(arm_.dof())), f, t);
  for (int i = 0; i < 3; ++i) {
    last_.force[i] = f[i] + params_.force_noise_std[i] * noise_(rng_);
    last_.torque[i] = t[i] + params_.torque_noise_std[i] * noise_(rng_);
  }
  last_.stamp_ns = now;
  out = last_;
  return hal::HalStatus::kOk;
}

}  // namespace sai::sim
