// MockArm: a hal::Arm for unit tests. By default an ideal plant (position integrates the
// commanded velocity over the time between reads, taken from an injectable clock). On top:
// scripted states (returned in order, one per read), injected faults (frozen or stale reads,
// NaN, read delays, dropped writes, fault codes), and a preallocated record of every command
// received. Fault injection is thread-safe (atomics) so a test can inject while the servo thread
// runs; read()/write() never allocate.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "hal/arm.hpp"

namespace sai::hal {

class MockArm : public Arm {
 public:
  using Clock = std::function<std::int64_t()>;

  enum class Fault : std::uint8_t {
    kNone = 0,
    kFreeze,      // reads return the previous sample again (same stamp), status kOk
    kStale,       // reads return kStale
    kNaN,         // position[joint] of reads is NaN
    kReadDelay,   // each read sleeps `delay_ns` before returning
    kDropWrites,  // writes return kOk but are ignored (and not recorded)
    kFaultCode,   // reads report DeviceState::kFault with `code`, status kFault
    kIoError,     // reads return kIoError
  };

  // `clock` gives the sample stamps and drives the ideal plant; default CLOCK_MONOTONIC.
  explicit MockArm(int dof, std::size_t record_capacity = 200000, Clock clock = {});

  int dof() const override { return dof_; }
  HalStatus read(ArmState& out) noexcept override;
  HalStatus write(const JointVelocityCommand& cmd) noexcept override;
  HalStatus enable() noexcept override;
  HalStatus disable() noexcept override;

  // Fault for the next `reads` reads (or until cleared when reads < 0). `value`: the joint for
  // kNaN, the delay in ns for kReadDelay, the fault code for kFaultCode.
  void inject(Fault f, int reads = -1, std::int64_t value = 0);
  void clear_fault();

  // States returned by the next reads, in order (their stamps are replaced by the clock unless
  // non-zero); afterwards the plant continues from the last scripted position.
  void set_script(std::vector<ArmState> states);
  void set_position(std::span<const double> q);

  bool enabled() const { return enabled_.load(); }
  std::size_t reads() const { return reads_.load(); }
  // Commands recorded so far (oldest first; stops recording when capacity is reached).
  std::span<const JointVelocityCommand> commands() const;
  std::size_t command_count() const { return n_commands_.load(); }
  const ArmState& plant() const { return plant_; }

 private:
  int dof_;
  Clock clock_;
  ArmState plant_{};
  ArmState last_{};
  JointArray cmd_velocity_{};
  std::int64_t last_integration_ns_ = 0;
  std::atomic<bool> enabled_{false};
  std::atomic<Fault> fault_{Fault::kNone};
  std::atomic<int> fault_reads_{0};
  std::atomic<std::int64_t> fault_value_{0};
  std::atomic<std::size_t> reads_{0};
  std::vector<ArmState> script_;
  std::size_t script_pos_ = 0;
  std::vector<JointVelocityCommand> record_;
  std::atomic<std::size_t> n_commands_{0};
};

}  // namespace sai::hal
