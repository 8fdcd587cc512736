// SimArm: the digital twin's arm plant behind hal::Arm. Commanded joint velocities pass a
// first-order actuator lag (time constant tau), are saturated at the joint velocity limits and
// integrated; a joint driven past a position limit locks the arm in a fault (as a real Panda
// does: fault code kFaultJointLimit + joint index), cleared by disable()+enable(). Reads report
// encoder-quantised positions and velocities with seeded Gaussian noise. The plant advances to
// the clock's time on every read in sub-steps of at most `max_substep_s`, so a late read sees
// the motion that really happened. Deterministic for a given seed and clock.
// Joint feed: every read() also publishes the true joint positions and their time through a
// triple buffer (wait-free), for one reader thread that follows the arm (the twin's liquid).
#pragma once

#include <cstdint>
#include <functional>
#include <random>

#include "hal/arm.hpp"
#include "shared/realtime/triple_buffer.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::sim {

struct SimArmParams {
  double actuator_tau_s = 0.02;            // first-order velocity lag
  double encoder_counts_per_rev = 262144;  // 18-bit encoders
  double position_noise_std = 2e-6;        // rad
  double velocity_noise_std = 2e-4;        // rad/s
  double max_substep_s = 0.0005;
  std::uint64_t seed = 1;
};

// True joint positions at stamp_ns (the plant's time), as published by SimArm::read.
struct JointFeed {
  hal::JointArray position{};
  std::int64_t stamp_ns = 0;
};

inline constexpr std::uint32_t kFaultJointLimit = 0x100;  // + joint index

class SimArm : public hal::Arm {
 public:
  using Clock = std::function<std::int64_t()>;
  SimArm(const robot::ArmModel& model, SimArmParams params, Clock clock = {});

  int dof() const override { return dof_; }
  hal::HalStatus read(hal::ArmState& out) noexcept override;
  hal::HalStatus write(const hal::JointVelocityCommand& cmd) noexcept override;
  hal::HalStatus enable() noexcept override;
  hal::HalStatus disable() noexcept override;

  // Advance the plant by dt seconds (used by read(); public for deterministic tests).
  void step(double dt) noexcept;
  void set_position(std::span<const double> q);
  const hal::JointArray& true_position() const { return q_; }
  const hal::JointArray& true_velocity() const { return dq_; }
  bool faulted() const { return fault_code_ != 0; }
  // The joint feed's reading side (one reader thread).
  realtime::TripleBuffer<JointFeed>& joint_feed() { return feed_; }

 private:
  const robot::ArmModel& model_;
  SimArmParams params_;
  Clock clock_;
  int dof_;
  hal::JointArray q_{};
  hal::JointArray dq_{};
  hal::JointArray cmd_{};
  bool enabled_ = false;
  std::uint32_t fault_code_ = 0;
  std::int64_t last_ns_ = 0;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  realtime::TripleBuffer<JointFeed> feed_;
};

}  // namespace sai::sim
