#include "hal/fault/fault_injecting_arm.hpp"

#include <cmath>
#include <limits>

#include "shared/realtime/clock.hpp"

namespace sai::hal::fault {

FaultInjectingArm::FaultInjectingArm(std::unique_ptr<hal::Arm> inner,
                                     const std::vector<FaultSpec>& specs, FaultTrigger& trigger,
                                     Clock clock)
    : inner_(std::move(inner)),
      trigger_(trigger),
      clock_(clock ? std::move(clock) : Clock(realtime::monotonic_ns)) {
  for (const auto& s : specs) {
    if (s.hal()) windows_.push_back(to_window(s));
  }
}

hal::HalStatus FaultInjectingArm::read(hal::ArmState& out) noexcept {
  const std::int64_t now = clock_();
  if (active(FaultKind::kReadError, now)) {
    (void)inner_->read(scratch_);  // the plant keeps advancing
    return hal::HalStatus::kIoError;
  }
  const hal::HalStatus st = inner_->read(out);
  if (active(FaultKind::kFrozenEncoder, now)) {
    for (int j = 0; j < hal::kMaxJoints; ++j) {
      out.position[j] = last_.position[j];
      out.velocity[j] = last_.velocity[j];
    }
    return st;  // stamp, device state and status pass through
  }
  if (active(FaultKind::kNanSensor, now)) {
    out.position[0] = std::numeric_limits<double>::quiet_NaN();
    out.velocity[0] = std::numeric_limits<double>::quiet_NaN();
    return st;
  }
  last_ = out;
  return st;
}

hal::HalStatus FaultInjectingArm::write(const hal::JointVelocityCommand& cmd) noexcept {
  const std::int64_t now = clock_();
  if (trigger_.t0() == 0) {
    for (int j = 0; j < cmd.dof && j < hal::kMaxJoints; ++j) {
      if (cmd.velocity[j] != 0.0) {
        trigger_.arm_at(now);
        break;
      }
    }
  }
  if (active(FaultKind::kWriteDropped, now)) return hal::HalStatus::kTimeout;
  return inner_->write(cmd);
}

}  // namespace sai::hal::fault
