#include "sim/arm/sim_arm.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "shared/realtime/clock.hpp"

namespace sai::sim {
SimArm::SimArm(const robot::ArmModel& model, SimArmParams params, Clock clock)
    : model_(model),
      params_(params),
      clock_(clock ? std::move(clock) : Clock(realtime::monotonic_ns)),
      dof_(model.chain.dof()),
      rng_(params.seed) {
  for (int i = 0; i < dof_ && i < static_cast<int>(model.home.size()); ++i) q_[i] = model.home[i];
}

void SimArm::set_position(std::span<const double> q) {
  for (int i = 0; i < dof_ && i < static_cast<int>(q.size()); ++i) q_[i] = q[i];
}

void SimArm::step(double dt) noexcept {
  if (dt <= 0.0) return;
  const double alpha = 1.0 - std::exp(-dt / params_.actuator_tau_s);
  for (int i = 0; i < dof_; ++i) {
    const auto& lim = model_.limits[static_cast<std::size_t>(i)];
    const double target = (enabled_ && fault_code_ == 0) ? cmd_[i] : 0.0;
    double v = dq_[i] + (target - dq_[i]) * alpha;
    v = std::clamp(v, -lim.vel_max, lim.vel_max);
    double q = q_[i] + v * dt;
    if (!lim.continuous && (q > lim.pos_max || q < lim.pos_min)) {
      q = std::clamp(q, lim.pos_min, lim.pos_max);
      v = 0.0;
      if (fault_code_ == 0) fault_code_ = kFaultJointLimit + static_cast<std::uint32_t>(i);
    }
    q_[i] = q;
    dq_[i] = v;
  }
}

hal::HalStatus SimArm::read(hal::ArmState& out) noexcept {
  const std::int64_t now = clock_();
  if (last_ns_ != 0) {
    double remaining = static_cast<double>(now - last_ns_) * 1e-9;
    remaining = std::min(remaining, 1.0);  // a debugger stop must not launch the arm
    while (remaining > 0.0) {
      const double h = std::min(remaining, params_.max_substep_s);
      step(h);
      remaining -= h;
    }
  }
  last_ns_ = now;
  JointFeed& feed = feed_.write_buffer();
  feed.position = q_;
  feed.stamp_ns = now;
  feed_.publish();
  const double quantum = 2.0 * std::numbers::pi / params_.encoder_counts_per_rev;
  out.dof = dof_;
  for (int i = 0; i < dof_; ++i) {
    const double noisy = q_[i] + params_.position_noise_std * noise_(rng_);
    out.position[i] = std::round(noisy / quantum) * quantum;
    out.velocity[i] = dq_[i] + params_.velocity_noise_std * noise_(rng_);
    out.effort[i] = 0.0;
  }
  out.stamp_ns = now;
  out.fault_code = fault_code_;
  if (fault_code_ != 0) {
    out.state = hal::DeviceState::kFault;
    return hal::HalStatus::kFault;
  }
  out.state = enabled_ ? hal::DeviceState::kEnabled : hal::DeviceState::kDisabled;
  return hal::HalStatus::kOk;
}

hal::HalStatus SimArm::write(const hal::JointVelocityCommand& cmd) noexcept {
  if (!enabled_) return hal::HalStatus::kDisabled;
  if (fault_code_ != 0) return hal::HalStatus::kFault;
  for (int i = 0; i < dof_; ++i) cmd_[i] = std::isfinite(cmd.velocity[i]) ? cmd.velocity[i] : 0.0;
  return hal::HalStatus::kOk;
}

hal::HalStatus SimArm::enable() noexcept {
  if (fault_code_ != 0) return hal::HalStatus::kFault;
  enabled_ = true;
  return hal::HalStatus::kOk;
}

hal::HalStatus SimArm::disable() noexcept {
  enabled_ = false;
  fault_code_ = 0;  // as on a Panda: a disable/enable cycle clears the reflex
  cmd_.fill(0.0);
  return hal::HalStatus::kOk;
}

}  // namespace sai::sim
