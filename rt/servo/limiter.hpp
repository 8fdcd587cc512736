// Per-joint command limiter: turns a target joint velocity into a command that respects, in
// this priority, position limits (braking envelope from the predicted position for the
// deceleration in force -- acc_max * accel_scale -- then a last-resort clamp toward the one-cycle
// bound that never changes the velocity by more than acc_max * dt), velocity, acceleration and
// jerk limits. Every command satisfies |a| <= acc_max and, except where the last-resort clamp
// engages, |da/dt| <= jerk_max (the jerk bound is applied after the acceleration clamp). The
// velocity tracker is jerk-limited and overshoot-free (the acceleration toward the target is
// capped so that it can be ramped back to zero, at the jerk limit, before the target velocity is
// reached). Allocation-free.
#pragma once

#include <span>

#include "hal/types.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt {

struct LimiterConfig {
  double dt = 0.001;           // servo period, s
  double limit_margin = 0.01;  // rad kept clear of each position limit
  double lookahead_s = 0.03;   // actuator lag covered by the braking envelope
};

class JointLimiter {
 public:
  JointLimiter(std::span<const robot::JointLimits> limits, LimiterConfig config);

  // One cycle. `target`: desired velocities; `q`, `dq_measured`: HAL state; `accel_scale`
  // (0, 1] scales acc_max (stopping uses the configured deceleration). Returns the command in
  // `out`; the limiter keeps the commanded velocity and acceleration as its state.
  void step(const hal::JointArray& target, const hal::JointArray& q,
            const hal::JointArray& dq_measured, double accel_scale, hal::JointArray& out) noexcept;

  void reset() noexcept;  // commanded velocity and acceleration to zero
  const hal::JointArray& velocity() const { return v_; }
  const hal::JointArray& acceleration() const { return a_; }
  bool stopped(double tol = 0.0) const;  // |commanded velocity| <= tol on every joint
  int dof() const { return dof_; }

  // Highest speed from which a joint can stop within `distance` under acc/jerk limits and the
  // lookahead (exposed for tests).
  double stop_speed(double distance, double acc, double jerk) const;

 private:
  int dof_;
  std::array<robot::JointLimits, hal::kMaxJoints> limits_{};
  LimiterConfig config_;
  hal::JointArray v_{};
  hal::JointArray a_{};
};

}  // namespace sai::rt
