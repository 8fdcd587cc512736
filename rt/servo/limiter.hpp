// Per-joint command limiter: turns a target joint velocity into a command that respects, in
// this priority, position limits (braking envelope from the predicted position for the
// deceleration in force -- acc_max * accel_scale -- then a last-resort clamp toward the one-cycle
// bound that never changes the velocity by more than acc_max * dt), velocity, acceleration and
// jerk limits. Every command satisfies |a| <= acc_max. While tracking (kTrack), except where the
// last-resort clamp engages, |da/dt| <= jerk_max (the jerk bound is applied after the
// acceleration clamp); the velocity tracker is jerk-limited and overshoot-free (the acceleration
// toward the target is capped so that it can be ramped back to zero, at the jerk limit, before the
// target velocity is reached).
//
// Stopping (kStop: Hold, Fault, e-stop, shutdown; the servo loop passes it whenever the arm is not
// Enabled): no joint's commanded speed |v| ever increases, from the first stop cycle on. An
// acceleration that was still raising the speed is dropped at once, so the jerk bound is relaxed
// for braking only: a stop's jerk is bounded by acc_max / dt (the acceleration changes by at most
// acc_max in one cycle); after that first cycle the deceleration ramps up at jerk_max as usual,
// and the last cycle may land on zero with a step of at most acc_max. The choice: a braking arm
// that speeds up for acc_max / jerk_max (0.2 s on the jaco2) is worse than one jerk of acc_max/dt
// (docs/safety.md "Braking"). Allocation-free.
#pragma once

#include <span>

#include "hal/types.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt {

// kTrack: follow the target; kStop: brake to zero, |v| never increasing (see above).
enum class LimiterMode { kTrack, kStop };

struct LimiterConfig {
  double dt = 0.001;           // servo period, s
  double limit_margin = 0.01;  // rad kept clear of each position limit
  double lookahead_s = 0.03;   // actuator lag covered by the braking envelope
};

class JointLimiter {
 public:
  JointLimiter(std::span<const robot::JointLimits> limits, LimiterConfig config);

  // One cycle. `target`: desired velocities (kStop brakes toward zero whatever the target);
  // `q`, `dq_measured`: HAL state; `accel_scale` (0, 1] scales acc_max (stopping uses the
  // configured deceleration). Returns the command in `out`; the limiter keeps the commanded
  // velocity and acceleration as its state.
  void step(const hal::JointArray& target, const hal::JointArray& q,
            const hal::JointArray& dq_measured, double accel_scale, LimiterMode mode,
            hal::JointArray& out) noexcept;

  void reset() noexcept;  // commanded velocity and acceleration to zero
  // Sets the commanded velocity and acceleration: for a model of a servo's limiter started from
  // that servo's snapshot (NMPC-MP's plan check, rt/nmpc/plan_check.hpp); the servo never calls it.
  void set_state(const hal::JointArray& v, const hal::JointArray& a) noexcept {
    v_ = v;
    a_ = a;
  }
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
