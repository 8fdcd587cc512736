#include "rt/servo/limiter.hpp"

#include <algorithm>
#include <cmath>

namespace sai::rt {

JointLimiter::JointLimiter(std::span<const robot::JointLimits> limits, LimiterConfig config)
    : dof_(static_cast<int>(std::min<std::size_t>(limits.size(), hal::kMaxJoints))),
      config_(config) {
  for (int i = 0; i < dof_; ++i)
    limits_[static_cast<std::size_t>(i)] = limits[static_cast<std::size_t>(i)];
}

void JointLimiter::reset() noexcept {
  v_.fill(0.0);
  a_.fill(0.0);
}

bool JointLimiter::stopped(double tol) const {
  for (int i = 0; i < dof_; ++i) {
    if (std::abs(v_[i]) > tol) return false;
  }
  return true;
}

double JointLimiter::stop_speed(double distance, double acc, double jerk) const {
  if (distance <= 0.0) return 0.0;
  // distance = v^2 / (2 a) + v * (a / (2 j) + dt + lookahead): the acceleration ramp, one cycle
  // of delay and the actuator lag; solved for v.
  const double tau = acc / (2.0 * jerk) + config_.dt + config_.lookahead_s;
  return acc * (-tau + std::sqrt(tau * tau + 2.0 * distance / acc));
}

void JointLimiter::step(const hal::JointArray& target, const hal::JointArray& q,
                        const hal::JointArray& dq_measured, double accel_scale, LimiterMode mode,
                        hal::JointArray& out) noexcept {
  const double dt = config_.dt;
  const bool stop = mode == LimiterMode::kStop;
  accel_scale = std::clamp(accel_scale, 1e-3, 1.0);
  for (int i = 0; i < dof_; ++i) {
    const auto& lim = limits_[static_cast<std::size_t>(i)];
    double acc = lim.acc_max * accel_scale;  // the deceleration in force (Hold: scaled)
    const double jerk = lim.jerk_max;
    double vt = stop ? 0.0 : std::clamp(target[i], -lim.vel_max, lim.vel_max);

    if (!lim.continuous) {
      // Braking envelope from where the joint will be once the actuator catches up, for the
      // deceleration in force.
      const double q_pred = q[i] + dq_measured[i] * config_.lookahead_s;
      const double up = lim.pos_max - config_.limit_margin - q_pred;
      const double down = q_pred - (lim.pos_min + config_.limit_margin);
      const double v_up = stop_speed(up, acc, jerk);
      const double v_down = stop_speed(down, acc, jerk);
      vt = std::clamp(vt, -v_down, v_up);
      // Already beyond that envelope (the scale dropped on entering Hold near a limit): brake
      // for the limit with everything the joint has.
      if (v_[i] > v_up || -v_[i] > v_down) acc = lim.acc_max;
    }

    // Jerk-limited, overshoot-free velocity tracking: with a = n * jerk * dt the velocity
    // still gained while ramping the acceleration back to zero is jerk * dt^2 * n(n+1)/2, so the
    // largest n with that <= |dv| keeps the approach monotone (discrete-time exact).
    const double dv = vt - v_[i];
    const double jdt = jerk * dt;
    const double ratio = std::abs(dv) / (jdt * dt);
    const double n = std::floor((std::sqrt(1.0 + 8.0 * ratio) - 1.0) / 2.0);
    const double a_ramp = std::max(n * jdt, std::min(std::abs(dv) / dt, jdt));
    const double a_des = std::copysign(std::min({acc, a_ramp, std::abs(dv) / dt}), dv);
    // The jerk bound is applied after the acceleration clamp, so it always holds: the result
    // lies between a_[i] and a_des, both within +-acc_max.
    double a_from = a_[i];
    double a_lo = a_from - jdt, a_hi = a_from + jdt;
    if (stop) {
      // Braking: an acceleration that still raises the speed is dropped at once, the jerk bound
      // relaxed to acc_max / dt (the acceleration changes by at most acc_max this cycle); from
      // there the deceleration ramps up at the jerk limit.
      if (a_from * v_[i] > 0.0) a_from = 0.0;
      a_lo = std::max(a_from - jdt, a_[i] - lim.acc_max);
      a_hi = std::max(a_lo, std::min(a_from + jdt, a_[i] + lim.acc_max));
    }
    double a = std::clamp(a_des, a_lo, a_hi);
    double v = v_[i] + a * dt;
    if (std::abs(vt - v) < 1e-9) v = vt;  // land exactly (a stop ends on an exact zero)
    v = std::clamp(v, -lim.vel_max, lim.vel_max);

    if (!lim.continuous) {
      // Last resort: head for the one-cycle bound of each limit, but never change the velocity
      // by more than acc_max * dt in one cycle (no velocity step; the envelope above normally
      // keeps this from engaging at all).
      const double max_step = lim.acc_max * dt;
      const double hi = (lim.pos_max - q[i]) / dt;
      const double lo = (lim.pos_min - q[i]) / dt;
      v = std::min(v, std::max(hi, v_[i] - max_step));
      v = std::max(v, std::min(lo, v_[i] + max_step));
      v = std::clamp(v, -lim.vel_max, lim.vel_max);
    }
    // Braking never raises the speed nor reverses the motion: v stays between 0 and the last
    // command (landing on zero takes at most acc_max * dt off the speed, since every bound above
    // keeps the change within that).
    if (stop) v = std::clamp(v, std::min(0.0, v_[i]), std::max(0.0, v_[i]));
    a_[i] = (v - v_[i]) / dt;
    v_[i] = v;
    out[i] = v;
  }
  for (int i = dof_; i < hal::kMaxJoints; ++i) out[i] = 0.0;
}

}  // namespace sai::rt
