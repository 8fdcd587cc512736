#include "hal/mock/mock_arm.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "shared/realtime/clock.hpp"

namespace sai::hal {
namespace {

void sleep_ns(std::int64_t ns) {
  timespec ts{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  while (nanosleep(&ts, &ts) != 0) {
  }
}

}  // namespace

MockArm::MockArm(int dof, std::size_t record_capacity, Clock clock)
    : dof_(std::clamp(dof, 1, kMaxJoints)),
      clock_(clock ? std::move(clock) : Clock(realtime::monotonic_ns)) {
  plant_.dof = dof_;
  plant_.state = DeviceState::kDisabled;
  last_ = plant_;
  record_.resize(record_capacity);
}

void MockArm::inject(Fault f, int reads, std::int64_t value) {
  fault_value_.store(value);
  fault_reads_.store(reads);
  fault_.store(f);
}

void MockArm::clear_fault() { fault_.store(Fault::kNone); }

void MockArm::set_script(std::vector<ArmState> states) {
  script_ = std::move(states);
  script_pos_ = 0;
}

void MockArm::set_position(std::span<const double> q) {
  for (int i = 0; i < dof_ && i < static_cast<int>(q.size()); ++i) plant_.position[i] = q[i];
}

std::span<const JointVelocityCommand> MockArm::commands() const {
  return {record_.data(), std::min(n_commands_.load(), record_.size())};
}

HalStatus MockArm::read(ArmState& out) noexcept {
  reads_.fetch_add(1);
  const std::int64_t now = clock_();
  // Ideal plant: integrate the commanded velocity since the last read.
  if (last_integration_ns_ != 0 && enabled_.load()) {
    const double dt = static_cast<double>(now - last_integration_ns_) * 1e-9;
    for (int i = 0; i < dof_; ++i) {
      plant_.velocity[i] = cmd_velocity_[i];
      plant_.position[i] += cmd_velocity_[i] * dt;
    }
  } else {
    for (int i = 0; i < dof_; ++i) plant_.velocity[i] = 0.0;
  }
  last_integration_ns_ = now;
  plant_.stamp_ns = now;
  plant_.state = enabled_.load() ? DeviceState::kEnabled : DeviceState::kDisabled;
  plant_.fault_code = 0;

  ArmState sample = plant_;
  if (script_pos_ < script_.size()) {
    sample = script_[script_pos_++];
    sample.dof = dof_;
    if (sample.stamp_ns == 0) sample.stamp_ns = now;
    plant_.position = sample.position;
  }

  Fault f = fault_.load();
  if (f != Fault::kNone) {
    const int left = fault_reads_.load();
    if (left == 0) {
      fault_.store(Fault::kNone);
      f = Fault::kNone;
    } else if (left > 0) {
      fault_reads_.store(left - 1);
    }
  }
  const std::int64_t value = fault_value_.load();
  switch (f) {
    case Fault::kNone:
    case Fault::kDropWrites:
      break;
    case Fault::kFreeze:
      out = last_;
      return HalStatus::kOk;
    case Fault::kStale:
      out = last_;
      return HalStatus::kStale;
    case Fault::kNaN:
      sample.position[static_cast<std::size_t>(std::clamp<std::int64_t>(value, 0, dof_ - 1))] =
          std::numeric_limits<double>::quiet_NaN();
      break;
    case Fault::kReadDelay:
      sleep_ns(value);
      break;
    case Fault::kFaultCode:
      sample.state = DeviceState::kFault;
      sample.fault_code = static_cast<std::uint32_t>(value);
      last_ = sample;
      out = sample;
      return HalStatus::kFault;
    case Fault::kIoError:
      return HalStatus::kIoError;
  }
  last_ = sample;
  out = sample;
  return HalStatus::kOk;
}

HalStatus MockArm::write(const JointVelocityCommand& cmd) noexcept {
  if (!enabled_.load()) return HalStatus::kDisabled;
  if (fault_.load() == Fault::kDropWrites) return HalStatus::kOk;
  for (int i = 0; i < dof_; ++i) cmd_velocity_[i] = cmd.velocity[i];
  const std::size_t n = n_commands_.load();
  if (n < record_.size()) {
    record_[n] = cmd;
    n_commands_.store(n + 1);
  }
  return HalStatus::kOk;
}

HalStatus MockArm::enable() noexcept {
  enabled_.store(true);
  return HalStatus::kOk;
}

HalStatus MockArm::disable() noexcept {
  enabled_.store(false);
  cmd_velocity_.fill(0.0);
  return HalStatus::kOk;
}

}  // namespace sai::hal
